# hotfire::core: the detection engine. Plain C++ (Eigen, Abseil status/strings only): no gRPC,
# protobuf, Prometheus or I/O, so the server, the clients and the offline tools share it.
hotfire_add_library(core)
target_link_libraries(hotfire_core
  PUBLIC Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE absl::str_format)
