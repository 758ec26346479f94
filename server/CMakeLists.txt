# hotfire::server: sessions, tenants and limits of the service (no gRPC in the session logic;
# the reactors and hotfired's main live beside it and link gRPC).
hotfire_add_library(server)
target_link_libraries(hotfire_server
  PUBLIC hotfire::core hotfire::formats hotfire::proto absl::status absl::statusor absl::strings
         absl::synchronization absl::time absl::flat_hash_map
  PRIVATE absl::str_format OpenSSL::Crypto)
