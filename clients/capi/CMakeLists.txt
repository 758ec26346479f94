# libhotfire_c.so.1: the C API of the client (include/hotfire/hotfire_c.h, docs/c-api.md), for
# LabVIEW, MATLAB, .NET, ctypes and plain C. A shared library exporting only the hotfire_* C
# functions: the C++ it is built from (hotfire::client and what it links, linked in statically)
# is hidden by the version script, so two copies of Hotfire's C++ in one process cannot clash and
# the library's ABI is its header. The soname's number is the C API's major version
# (HOTFIRE_C_API_VERSION), independent of the project's.
file(GLOB HOTFIRE_CAPI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
add_library(hotfire_c SHARED ${HOTFIRE_CAPI_SOURCES})
add_library(hotfire::c ALIAS hotfire_c)
hotfire_configure_target(hotfire_c)
target_include_directories(hotfire_c PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                            $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hotfire_c PRIVATE hotfire::client hotfire::formats hotfire::core hotfire::version
                      absl::status absl::statusor absl::strings absl::time absl::synchronization)
set_target_properties(hotfire_c PROPERTIES
  OUTPUT_NAME hotfire_c VERSION 1.0.0 SOVERSION 1
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_options(hotfire_c PRIVATE "-Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/hotfire_c.map"
                    "-Wl,--no-undefined")
set_property(TARGET hotfire_c APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/hotfire_c.map)
# A shared library needs position-independent code in the static libraries it takes in.
set_target_properties(hotfire_core hotfire_formats hotfire_proto hotfire_protocol hotfire_grpc_service hotfire_client hotfire_version
                      PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Installed and exported with the C++ client's development files (component client-dev) by
# cmake/HotfireExport.cmake, as Hotfire::c.
