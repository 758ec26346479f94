# hotfire::eval: scoring of alarm episodes against labelled intervals (detection, delay, F1, NAB).
hotfire_add_library(eval)
target_link_libraries(hotfire_eval PUBLIC hotfire::core absl::status absl::statusor absl::strings
                                   PRIVATE absl::str_format)
