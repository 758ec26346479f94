# hotfire::service: the gRPC boundary of hotfired (HotfireService and its reactors, structured
# logs). The session logic it serves is hotfire::server, which has no gRPC in it.
hotfire_add_library(service)
target_link_libraries(hotfire_service
  PUBLIC hotfire::server hotfire::protocol hotfire::archive hotfire::grpc_service gRPC::grpc++ absl::synchronization absl::time absl::status
         absl::statusor absl::flat_hash_map
  PRIVATE absl::strings absl::str_format absl::random_random)
