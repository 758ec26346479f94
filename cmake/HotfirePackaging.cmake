# Installing and packaging Hotfire (docs/install.md): the install rules that belong to no target
# (systemd units, /etc/hotfire, documentation, copyright files) and CPack's Debian packages.
#
# Three install COMPONENTs, one Debian package each (scripts/build-packages.sh builds them):
#   hotfire            the `hotfire` command-line tool
#   hotfired           hotfired, hotfire-health-probe, hotfired.service, /etc/hotfire/hotfired.flags,
#                      /etc/hotfire/tenants.example.json; the user `hotfire`, /etc/hotfire/tls
#                      and /var/lib/hotfire from its postinst and the unit's StateDirectory
#   hotfire-dashboard  hotfire-dashboard, its page (with uPlot), its unit,
#                      /etc/hotfire/hotfire-dashboard.flags and nginx's HTTPS configuration for it
# The programs' own install rules (server/, clients/cli/, clients/dashboard/) name these
# components. `cmake --install build` installs all three, plus whatever other components the
# tree has; cpack packages these three only.
include(GNUInstallDirs)

set(HOTFIRE_PACKAGE_MAINTAINER "Hotfire developers <dev@hotfire>" CACHE STRING
    "The Maintainer field of Hotfire's Debian packages")
set(HOTFIRE_DEPLOY_DIR ${PROJECT_SOURCE_DIR}/deploy)
set(HOTFIRE_PACKAGING_WORK ${PROJECT_BINARY_DIR}/packaging)

# hotfire_install_configured(<component> <template> config|unit <installed name>): the
# template configured at install time with the install prefix's paths
# (cmake/HotfireInstallConfigured.cmake says which).
function(hotfire_install_configured component template kind name)
  install(CODE "set(HOTFIRE_TEMPLATE \"${template}\")
set(HOTFIRE_KIND ${kind})
set(HOTFIRE_NAME \"${name}\")
set(HOTFIRE_WORK \"${HOTFIRE_PACKAGING_WORK}/configured\")
include(\"${PROJECT_SOURCE_DIR}/cmake/HotfireInstallConfigured.cmake\")"
          COMPONENT ${component})
endfunction()

# The machine-readable copyright file of one package (deploy/debian/copyright.in): Hotfire's
# Apache-2.0 for every file, and what its programs link, compile in or ship.
function(hotfire_copyright package)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "LINKED;COMPILED_IN;FILES;LICENSES")
  set(HOTFIRE_PACKAGE ${package})
  set(HOTFIRE_VERSION ${PROJECT_VERSION})
  list(JOIN arg_LINKED "\n" HOTFIRE_COPYRIGHT_LINKED)
  set(HOTFIRE_COPYRIGHT_COMPILED_IN "")
  if(arg_COMPILED_IN)
    list(JOIN arg_COMPILED_IN "\n" lines)
    set(HOTFIRE_COPYRIGHT_COMPILED_IN " .\n Compiled into its programs from header-only code (no separate package at run time):\n${lines}")
  endif()
  set(HOTFIRE_COPYRIGHT_FILES "")
  foreach(file IN LISTS arg_FILES)
    file(READ ${file} text)
    string(APPEND HOTFIRE_COPYRIGHT_FILES "\n${text}")
  endforeach()
  set(HOTFIRE_COPYRIGHT_LICENSES "")
  foreach(file IN LISTS arg_LICENSES)
    file(READ ${file} text)
    string(APPEND HOTFIRE_COPYRIGHT_LICENSES "\n${text}")
  endforeach()
  configure_file(${HOTFIRE_DEPLOY_DIR}/debian/copyright.in ${HOTFIRE_PACKAGING_WORK}/${package}/copyright @ONLY)
  install(FILES ${HOTFIRE_PACKAGING_WORK}/${package}/copyright DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/${package}
          COMPONENT ${package})
endfunction()

# The Debian package's maintainer scripts (deploy/debian/*.in) for a package with a systemd unit.
function(hotfire_maintainer_scripts package unit state)
  set(HOTFIRE_PACKAGE ${package})
  set(HOTFIRE_UNIT ${unit})
  set(HOTFIRE_STATE ${state})
  foreach(script postinst prerm postrm)
    configure_file(${HOTFIRE_DEPLOY_DIR}/debian/${script}.in ${HOTFIRE_PACKAGING_WORK}/${package}/${script} @ONLY
                   FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  endforeach()
endfunction()

# conffiles: what dpkg keeps when the operator changed it (CPack marks nothing by itself).
function(hotfire_conffiles package)
  list(JOIN ARGN "\n" lines)
  file(WRITE ${HOTFIRE_PACKAGING_WORK}/${package}/conffiles "${lines}\n")
endfunction()

set(hotfire_linked_common
  " gRPC (libgrpc++1.51, libgrpc29): Apache-2.0"
  " Protocol Buffers (libprotobuf32): BSD-3-Clause"
  " Abseil (libabsl20220623): Apache-2.0"
  " OpenSSL 3 (libssl3): Apache-2.0"
  " RE2 (libre2-9, through gRPC): BSD-3-Clause"
  " c-ares (libc-ares2, through gRPC): MIT"
  " zlib (zlib1g, through gRPC): Zlib"
  " the GNU C and C++ libraries (libc6, libstdc++6, libgcc-s1): LGPL-2.1+ and GPL-3+ with the GCC Runtime Library Exception")
set(hotfire_eigen " Eigen 3.4 (libeigen3-dev, the detectors' linear algebra): MPL-2.0")

# HDF5 recordings (docs/recordings.md): the CLI loads Debian's libhdf5 and, through it (built
# with its read-only S3 driver, so with libcurl), these; hotfired and the dashboard link libhdf5
# --as-needed and do not (formats/CMakeLists.txt).
set(hotfire_linked_hdf5
  " HDF5 (libhdf5-103-1, HDF5 recordings): BSD-3-Clause"
  " libaec (libaec0, libsz2, through HDF5): BSD-2-Clause"
  " curl (libcurl4, through HDF5): curl"
  " nghttp2, Brotli, libpsl, libffi (libnghttp2-14, libbrotli1, libpsl5, libffi8, through curl): MIT"
  " GnuTLS (libgnutls30), libtasn1 (libtasn1-6), librtmp (librtmp1), through curl: LGPL-2.1+"
  " Nettle (libnettle8, libhogweed6), GMP (libgmp10), libidn2 (libidn2-0), libunistring (libunistring2), through curl: LGPL-3+ or GPL-2+"
  " p11-kit (libp11-kit0), libssh2 (libssh2-1), zstd (libzstd1), through curl: BSD-3-Clause"
  " MIT Kerberos (libgssapi-krb5-2, libkrb5-3, libk5crypto3, libkrb5support0), com_err (libcom-err2), through curl: MIT"
  " keyutils (libkeyutils1, through Kerberos): LGPL-2+"
  " OpenLDAP (libldap-2.5-0, through curl): OpenLDAP-2.8"
  " Cyrus SASL (libsasl2-2, through OpenLDAP): BSD-4-Clause-style (CMU)")

# --- hotfire: the command-line tool -------------------------------------------------------------
hotfire_copyright(hotfire LINKED ${hotfire_linked_common} ${hotfire_linked_hdf5} COMPILED_IN "${hotfire_eigen}")
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/client.md ${PROJECT_SOURCE_DIR}/docs/configuration.md
              ${PROJECT_SOURCE_DIR}/docs/tuning.md ${PROJECT_SOURCE_DIR}/docs/evaluation.md ${PROJECT_SOURCE_DIR}/docs/licenses.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/hotfire COMPONENT hotfire)

# --- hotfired: the service ----------------------------------------------------------------------
hotfire_copyright(hotfired
  LINKED ${hotfire_linked_common}
         " prometheus-cpp (libprometheus-cpp-core1.0, libprometheus-cpp-pull1.0): MIT"
         " CivetWeb (libcivetweb1, prometheus-cpp's HTTP server): MIT"
         " SQLite (libsqlite3-0, the run archive): public domain"
  COMPILED_IN "${hotfire_eigen}")
hotfire_install_configured(hotfired ${HOTFIRE_DEPLOY_DIR}/systemd/hotfired.service.in unit hotfired.service)
hotfire_install_configured(hotfired ${HOTFIRE_DEPLOY_DIR}/etc/hotfired.flags.in config hotfired.flags)
hotfire_install_configured(hotfired ${HOTFIRE_DEPLOY_DIR}/tenants.example.json config tenants.example.json)
install(FILES ${PROJECT_SOURCE_DIR}/docs/install.md ${PROJECT_SOURCE_DIR}/docs/operations.md ${PROJECT_SOURCE_DIR}/docs/tenants.md
              ${PROJECT_SOURCE_DIR}/docs/durability.md ${PROJECT_SOURCE_DIR}/docs/archive.md ${PROJECT_SOURCE_DIR}/docs/metrics.md
              ${PROJECT_SOURCE_DIR}/docs/service.md ${PROJECT_SOURCE_DIR}/docs/licenses.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/hotfired COMPONENT hotfired)
install(FILES ${HOTFIRE_DEPLOY_DIR}/prometheus/hotfire_rules.yml ${HOTFIRE_DEPLOY_DIR}/prometheus/prometheus.yml
              ${HOTFIRE_DEPLOY_DIR}/grafana/hotfire-dashboard.json
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/hotfired/examples COMPONENT hotfired)
hotfire_maintainer_scripts(hotfired hotfired.service yes)
hotfire_conffiles(hotfired /etc/hotfire/hotfired.flags /etc/hotfire/tenants.example.json)

# --- hotfire-dashboard: the web dashboard -------------------------------------------------------
set(hotfire_uplot ${PROJECT_SOURCE_DIR}/clients/dashboard/web/node_modules/uplot)
hotfire_copyright(hotfire-dashboard
  LINKED ${hotfire_linked_common} " CivetWeb (libcivetweb1, the HTTP server): MIT"
  FILES ${HOTFIRE_DEPLOY_DIR}/debian/copyright-uplot.txt
  LICENSES ${HOTFIRE_DEPLOY_DIR}/debian/license-mit.txt)
hotfire_install_configured(hotfire-dashboard ${HOTFIRE_DEPLOY_DIR}/systemd/hotfire-dashboard.service.in unit
                           hotfire-dashboard.service)
hotfire_install_configured(hotfire-dashboard ${HOTFIRE_DEPLOY_DIR}/etc/hotfire-dashboard.flags.in config
                           hotfire-dashboard.flags)
install(FILES ${PROJECT_SOURCE_DIR}/docs/dashboard.md ${PROJECT_SOURCE_DIR}/docs/install.md ${PROJECT_SOURCE_DIR}/docs/licenses.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/hotfire-dashboard COMPONENT hotfire-dashboard)
# HTTPS in front of the dashboard: nginx's configuration (docs/dashboard.md#https).
install(FILES ${HOTFIRE_DEPLOY_DIR}/nginx/dashboard.conf ${HOTFIRE_DEPLOY_DIR}/nginx/hotfire-dashboard-proxy.conf
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/hotfire-dashboard/examples/nginx COMPONENT hotfire-dashboard)
hotfire_maintainer_scripts(hotfire-dashboard hotfire-dashboard.service no)
hotfire_conffiles(hotfire-dashboard /etc/hotfire/hotfire-dashboard.flags)

# --- CPack: the Debian packages -----------------------------------------------------------------
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME hotfire)
set(CPACK_PACKAGE_VENDOR Hotfire)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "${HOTFIRE_PACKAGE_MAINTAINER}")
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
set(CPACK_PACKAGE_DIRECTORY ${PROJECT_BINARY_DIR}/packages)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES TRUE)
set(CPACK_COMPONENTS_ALL hotfire hotfired hotfire-dashboard)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # <name>_<version>-<release>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)

set(CPACK_DEBIAN_HOTFIRE_PACKAGE_NAME hotfire)
set(CPACK_COMPONENT_HOTFIRE_DESCRIPTION
    "Hotfire command-line tool: offline detection, replay against hotfired\n\
hotfire simulates, detects, evaluates and tunes model-based fault detection (CUSUM over model\n\
residuals) on rocket-engine test-bench recordings, and is the bench-side client of hotfired:\n\
replay, sessions, watch, tenants hash-token. Advisory: never the interlock.")
set(CPACK_DEBIAN_HOTFIRE_PACKAGE_SUGGESTS "hotfired")

set(CPACK_DEBIAN_HOTFIRED_PACKAGE_NAME hotfired)
set(CPACK_COMPONENT_HOTFIRED_DESCRIPTION
    "Hotfire service: fault-detection sessions for test benches over gRPC\n\
hotfired runs multi-tenant detector sessions for test runs behind streaming gRPC, with durable\n\
sessions, a run archive, Prometheus metrics and grpc.health.v1 (hotfire-health-probe). Ships a\n\
hardened systemd unit and its flags in /etc/hotfire. Advisory: never the interlock.")
set(CPACK_DEBIAN_HOTFIRED_PACKAGE_DEPENDS "passwd")  # useradd, groupadd in postinst
set(CPACK_DEBIAN_HOTFIRED_PACKAGE_SUGGESTS "hotfire, hotfire-dashboard")
set(CPACK_DEBIAN_HOTFIRED_PACKAGE_CONTROL_EXTRA
    ${HOTFIRE_PACKAGING_WORK}/hotfired/postinst ${HOTFIRE_PACKAGING_WORK}/hotfired/prerm
    ${HOTFIRE_PACKAGING_WORK}/hotfired/postrm ${HOTFIRE_PACKAGING_WORK}/hotfired/conffiles)

set(CPACK_DEBIAN_HOTFIRE-DASHBOARD_PACKAGE_NAME hotfire-dashboard)
set(CPACK_COMPONENT_HOTFIRE-DASHBOARD_DESCRIPTION
    "Hotfire web dashboard: live plots of hotfired sessions\n\
hotfire-dashboard serves a browser page (uPlot over server-sent events) with a tenant's live\n\
and recent runs, each detector's residual, CUSUM sums and flags, and alarm acknowledgement, as a\n\
watch client of hotfired under its tenants and roles. Ships a hardened systemd unit.")
set(CPACK_DEBIAN_HOTFIRE-DASHBOARD_PACKAGE_DEPENDS "passwd")
# HTTPS is nginx's in front of the dashboard (deploy/nginx/dashboard.conf, docs/dashboard.md).
set(CPACK_DEBIAN_HOTFIRE-DASHBOARD_PACKAGE_SUGGESTS "hotfired, nginx-light | nginx")
set(CPACK_DEBIAN_HOTFIRE-DASHBOARD_PACKAGE_CONTROL_EXTRA
    ${HOTFIRE_PACKAGING_WORK}/hotfire-dashboard/postinst ${HOTFIRE_PACKAGING_WORK}/hotfire-dashboard/prerm
    ${HOTFIRE_PACKAGING_WORK}/hotfire-dashboard/postrm ${HOTFIRE_PACKAGING_WORK}/hotfire-dashboard/conffiles)

include(CPack)
