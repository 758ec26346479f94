# hotfire::metrics: hotfired's Prometheus series (prometheus-cpp). hotfire::server reports
# through its SessionObserver interface and knows nothing of Prometheus; this library is linked
# by hotfired only.
hotfire_add_library(metrics)
target_link_libraries(hotfire_metrics
  PUBLIC hotfire::server prometheus-cpp::core gRPC::grpc++ absl::synchronization absl::time absl::flat_hash_map
  PRIVATE absl::strings hotfire::proto)
