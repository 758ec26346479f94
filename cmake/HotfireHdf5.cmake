# HDF5 (Debian's libhdf5-dev) for hotfire::formats' HDF5 recordings: the imported target
# hotfire::hdf5 and the link feature HOTFIRE_AS_NEEDED. Included by the top-level CMakeLists.txt
# and, installed beside it, by HotfireConfig.cmake, so a consumer of the exported targets gets
# the same target the build linked.
#
# Through pkg-config, whose hdf5.pc names just -lhdf5 (FindHDF5 takes h5cc's link line, which
# adds libcurl and libcrypto to every program). A SHARED IMPORTED target of that one file, not
# pkg_check_modules' INTERFACE target, so that $<LINK_LIBRARY:HOTFIRE_AS_NEEDED,hotfire::hdf5>
# applies: only a program that calls into libhdf5 records it as NEEDED (formats/CMakeLists.txt).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HOTFIRE_HDF5 REQUIRED hdf5)
find_library(HOTFIRE_HDF5_LIBRARY NAMES ${HOTFIRE_HDF5_LIBRARIES} PATHS ${HOTFIRE_HDF5_LIBRARY_DIRS}
             NO_DEFAULT_PATH REQUIRED)
if(NOT TARGET hotfire::hdf5)
  add_library(hotfire::hdf5 SHARED IMPORTED)
  set_target_properties(hotfire::hdf5 PROPERTIES IMPORTED_LOCATION ${HOTFIRE_HDF5_LIBRARY}
                        INTERFACE_INCLUDE_DIRECTORIES "${HOTFIRE_HDF5_INCLUDE_DIRS}")
endif()
set(CMAKE_LINK_LIBRARY_USING_HOTFIRE_AS_NEEDED "LINKER:--push-state,--as-needed" "<LINK_ITEM>" "LINKER:--pop-state")
set(CMAKE_LINK_LIBRARY_USING_HOTFIRE_AS_NEEDED_SUPPORTED TRUE)
