# hotfire::formats: files people and tools exchange: CSV recordings, labels, per-sample outputs,
# and JSON run configurations read through protobuf's JSON mapping into hotfire::core structs.
file(GLOB HOTFIRE_FORMATS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
if(NOT HOTFIRE_FORMATS_SOURCES)  # scaffolding while the tree is being built up
  return()
endif()
add_library(hotfire_formats ${HOTFIRE_FORMATS_SOURCES})
add_library(hotfire::formats ALIAS hotfire_formats)
hotfire_configure_target(hotfire_formats)
target_include_directories(hotfire_formats PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hotfire_formats
  PUBLIC hotfire::core absl::status absl::statusor absl::strings
  PRIVATE hotfire::proto absl::str_format)
