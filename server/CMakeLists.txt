# hotfire::server: sessions, tenants and limits of the service (no gRPC in the session logic;
# the reactors and hotfired's main live beside it and link gRPC).
hotfire_add_library(server)
target_link_libraries(hotfire_server
  PUBLIC hotfire::core hotfire::formats hotfire::proto hotfire::protocol hotfire::auth hotfire::journal hotfire::archive absl::status absl::statusor
         absl::strings absl::synchronization absl::time absl::flat_hash_map
  PRIVATE absl::str_format OpenSSL::Crypto)
add_subdirectory(service)
add_subdirectory(metrics)
add_subdirectory(journal)
add_subdirectory(archive)

# The build's version: the project version and, in a git checkout, the commit.
execute_process(COMMAND git describe --always --dirty --match "v*"
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE HOTFIRE_GIT_DESCRIBE
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
set(HOTFIRE_VERSION "${PROJECT_VERSION}")
if(HOTFIRE_GIT_DESCRIBE)
  set(HOTFIRE_VERSION "${PROJECT_VERSION}+g${HOTFIRE_GIT_DESCRIBE}")
endif()

add_executable(hotfired hotfired_main.cc)
hotfire_configure_target(hotfired)
target_compile_definitions(hotfired PRIVATE HOTFIRE_VERSION="${HOTFIRE_VERSION}")
target_link_libraries(hotfired PRIVATE hotfire::service hotfire::metrics hotfire::cmdline prometheus-cpp::pull
                      gRPC::grpc++_reflection absl::cleanup absl::flags absl::synchronization absl::time)

# hotfire-health-probe: grpc.health.v1 Check as an exit code, for HEALTHCHECK and people.
add_executable(hotfire-health-probe health_probe_main.cc)
hotfire_configure_target(hotfire-health-probe)
target_link_libraries(hotfire-health-probe PRIVATE hotfire::grpc_std gRPC::grpc++ hotfire::cmdline absl::flags
                      absl::strings absl::time)

# Installed (cmake --install; the hotfired Debian package, cmake/HotfirePackaging.cmake) into <prefix>/bin.
install(TARGETS hotfired hotfire-health-probe RUNTIME DESTINATION bin COMPONENT hotfired)
