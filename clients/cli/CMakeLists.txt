# `hotfire`: the command-line tool: offline (simulate, detect, evaluate) and the bench-side client
# of hotfired (replay, sessions, watch, tenants hash-token).
file(GLOB HOTFIRE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(hotfire ${HOTFIRE_CLI_SOURCES})
hotfire_configure_target(hotfire)
target_link_libraries(hotfire PRIVATE hotfire::tune)
target_link_libraries(hotfire PRIVATE hotfire::core hotfire::sim hotfire::eval hotfire::formats hotfire::client hotfire::server
                      absl::flags absl::flags_parse absl::flags_usage absl::status absl::statusor
                      absl::strings absl::str_format absl::time)

# Installed (cmake --install; the hotfire Debian package, cmake/HotfirePackaging.cmake) into <prefix>/bin.
install(TARGETS hotfire RUNTIME DESTINATION bin COMPONENT hotfire)
