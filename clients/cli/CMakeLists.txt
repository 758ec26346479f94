# `hotfire`: the command-line tool: offline (simulate, detect, evaluate, tune, config check) and
# the bench-side client of hotfired (replay, sessions, watch, tenants hash-token). Each command
# parses its own flags with CLI11 (Debian's libcli11-dev, header-only; command_line.h says why).
find_package(CLI11 2.1 REQUIRED CONFIG)
file(GLOB HOTFIRE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(hotfire ${HOTFIRE_CLI_SOURCES})
hotfire_configure_target(hotfire)
target_link_libraries(hotfire PRIVATE hotfire::tune hotfire::version hotfire::suggest CLI11::CLI11)
target_link_libraries(hotfire PRIVATE hotfire::core hotfire::sim hotfire::eval hotfire::formats hotfire::client hotfire::auth
                      absl::status absl::statusor absl::strings absl::str_format absl::time)

# Installed (cmake --install; the hotfire Debian package, cmake/HotfirePackaging.cmake) into <prefix>/bin.
install(TARGETS hotfire RUNTIME DESTINATION bin COMPONENT hotfire)
