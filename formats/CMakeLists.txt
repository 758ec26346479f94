# hotfire::formats: files people and tools exchange: CSV recordings, labels, per-sample outputs,
# and JSON run configurations read through protobuf's JSON mapping into hotfire::core structs.
hotfire_add_library(formats)
target_link_libraries(hotfire_formats
  PUBLIC hotfire::core hotfire::proto absl::status absl::statusor absl::strings absl::time
  PRIVATE absl::str_format)
