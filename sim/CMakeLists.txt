# hotfire::sim: the water-circuit simulator that makes reference runs (richer than the detectors' model).
hotfire_add_library(sim)
target_link_libraries(hotfire_sim PUBLIC hotfire::core absl::status absl::statusor absl::strings
                                  PRIVATE absl::str_format)
