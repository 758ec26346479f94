# hotfire::core: the detection engine. Plain C++ (Eigen, Abseil status/strings only): no gRPC,
# protobuf, Prometheus or I/O, so the server, the clients and the offline tools share it.
file(GLOB HOTFIRE_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
if(NOT HOTFIRE_CORE_SOURCES)  # scaffolding while the tree is being built up
  return()
endif()
add_library(hotfire_core ${HOTFIRE_CORE_SOURCES})
add_library(hotfire::core ALIAS hotfire_core)
hotfire_configure_target(hotfire_core)
target_include_directories(hotfire_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hotfire_core
  PUBLIC Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE absl::str_format)
