# Runs at install time (cmake --install, cpack), once per file, from install(CODE) rules that
# cmake/HotfirePackaging.cmake writes: configures one template (a systemd unit, a flag file) with
# the paths of the prefix being installed to, and installs it. The paths follow the prefix given
# at install time (`cmake --install build --prefix P`), not the one CMake was configured with:
#   prefix /usr (the Debian packages):  /etc/hotfire, /lib/systemd/system
#   any other prefix P:                 P/etc/hotfire, P/lib/systemd/system
# Inputs: HOTFIRE_TEMPLATE (the .in file), HOTFIRE_KIND (config: a file of /etc/hotfire, which
# an install never overwrites once the operator has changed it; unit: a systemd unit),
# HOTFIRE_NAME (the installed file's name), HOTFIRE_WORK (a folder of the build tree).
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(HOTFIRE_SYSCONFDIR /etc/hotfire)
  set(hotfire_unitdir /lib/systemd/system)
else()
  set(HOTFIRE_SYSCONFDIR "${CMAKE_INSTALL_PREFIX}/etc/hotfire")
  set(hotfire_unitdir "${CMAKE_INSTALL_PREFIX}/lib/systemd/system")
endif()
set(HOTFIRE_BINDIR "${CMAKE_INSTALL_PREFIX}/bin")
set(HOTFIRE_DATADIR "${CMAKE_INSTALL_PREFIX}/share")
set(HOTFIRE_DOCDIR "${CMAKE_INSTALL_PREFIX}/share/doc")

string(MD5 hotfire_prefix_key "${CMAKE_INSTALL_PREFIX}")
set(hotfire_configured "${HOTFIRE_WORK}/${hotfire_prefix_key}/${HOTFIRE_NAME}")
configure_file("${HOTFIRE_TEMPLATE}" "${hotfire_configured}" @ONLY)

if(HOTFIRE_KIND STREQUAL "config")
  set(hotfire_destination "${HOTFIRE_SYSCONFDIR}")
  set(hotfire_installed "$ENV{DESTDIR}${hotfire_destination}/${HOTFIRE_NAME}")
  if(EXISTS "${hotfire_installed}")
    file(READ "${hotfire_installed}" hotfire_theirs)
    file(READ "${hotfire_configured}" hotfire_ours)
    if(NOT hotfire_theirs STREQUAL hotfire_ours)
      # The operator's edits stay; the new version lands beside them (dpkg asks instead).
      message(STATUS "Keeping: ${hotfire_installed} (changed); the new one is ${HOTFIRE_NAME}.new")
      file(INSTALL "${hotfire_configured}" DESTINATION "${hotfire_destination}" RENAME "${HOTFIRE_NAME}.new"
           PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ)
      return()
    endif()
  endif()
elseif(HOTFIRE_KIND STREQUAL "unit")
  set(hotfire_destination "${hotfire_unitdir}")
else()
  message(FATAL_ERROR "HotfireInstallConfigured.cmake: HOTFIRE_KIND is '${HOTFIRE_KIND}', not config or unit")
endif()
file(INSTALL "${hotfire_configured}" DESTINATION "${hotfire_destination}"
     PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ)
