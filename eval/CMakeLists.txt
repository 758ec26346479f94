# hotfire::eval: scoring of alarm episodes against labelled intervals (detection, delay, F1, NAB).
file(GLOB HOTFIRE_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
if(NOT HOTFIRE_EVAL_SOURCES)  # scaffolding while the tree is being built up
  return()
endif()
add_library(hotfire_eval ${HOTFIRE_EVAL_SOURCES})
add_library(hotfire::eval ALIAS hotfire_eval)
hotfire_configure_target(hotfire_eval)
target_include_directories(hotfire_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hotfire_eval PUBLIC hotfire::core absl::status absl::statusor absl::strings
                                     PRIVATE absl::str_format)
