# hotfire::protocol: the wire contract of SessionService that both sides write (the reason
# trailer and its strings, the routing and authorization metadata, the batch-shape rules), so
# that hotfired and the clients cannot drift apart. Plain values and functions on protobuf
# messages: no gRPC, no I/O. Installed with the C++ client (cmake/HotfireExport.cmake).
hotfire_add_library(protocol)
target_link_libraries(hotfire_protocol
  PUBLIC hotfire::proto absl::status absl::statusor absl::flat_hash_map
  PRIVATE absl::strings)
