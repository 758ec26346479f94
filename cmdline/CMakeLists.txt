# The command-line conventions of Hotfire's programs. Two libraries, so that a parser other than
# Abseil's (the `hotfire` tool) can take the suggestions without Abseil flags:
#   hotfire::suggest   "did you mean" by edit distance (plain strings)
#   hotfire::cmdline   the daemons' Abseil flags: -h/--help, --version, exit 2 with a suggestion,
#                      and the seconds convention of their duration flags
add_library(hotfire_suggest src/suggest.cc)
add_library(hotfire::suggest ALIAS hotfire_suggest)
hotfire_configure_target(hotfire_suggest)
target_include_directories(hotfire_suggest PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)

add_library(hotfire_cmdline src/daemon_flags.cc src/seconds_flag.cc)
add_library(hotfire::cmdline ALIAS hotfire_cmdline)
hotfire_configure_target(hotfire_cmdline)
target_include_directories(hotfire_cmdline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hotfire_cmdline
  PUBLIC absl::status absl::statusor absl::time
  PRIVATE hotfire::suggest hotfire::version absl::flags absl::flags_parse absl::flags_usage absl::flags_reflection
          absl::strings absl::str_format)
