# hotfire::sim: the water-circuit simulator that makes reference runs (richer than the detectors' model).
file(GLOB HOTFIRE_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
if(NOT HOTFIRE_SIM_SOURCES)  # scaffolding while the tree is being built up
  return()
endif()
add_library(hotfire_sim ${HOTFIRE_SIM_SOURCES})
add_library(hotfire::sim ALIAS hotfire_sim)
hotfire_configure_target(hotfire_sim)
target_include_directories(hotfire_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hotfire_sim PUBLIC hotfire::core absl::status absl::statusor absl::strings
                                     PRIVATE absl::str_format)
