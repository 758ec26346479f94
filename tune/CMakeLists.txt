# hotfire::tune: chooses detector settings for a false-alarm target from fault-free recordings
# (`hotfire tune`, docs/tuning.md). The search reuses each residual generator's output across all
# threshold candidates; run-length theory (core/include/hotfire/run_length.h) carries the promise.
# The tuned configuration is written through hotfire::formats' protobuf JSON mapping.
hotfire_add_library(tune)
target_link_libraries(hotfire_tune
  PUBLIC hotfire::core hotfire::formats absl::status absl::statusor absl::strings
  PRIVATE absl::str_format protobuf::libprotobuf)
