file(GLOB HOTFIRE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_benchmark.cc)
foreach(source ${HOTFIRE_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  hotfire_configure_target(${name})
  target_link_libraries(${name} PRIVATE hotfire::core benchmark::benchmark benchmark::benchmark_main)
endforeach()

# The service's load generator and the transport's ceiling it is measured against (plain
# programs, not Google Benchmark ones: they start servers and drive gRPC streams). See
# docs/service-performance.md.
add_executable(hotfire_noop_server hotfire_noop_server.cc)
hotfire_configure_target(hotfire_noop_server)
target_link_libraries(hotfire_noop_server PRIVATE hotfire::service hotfire::grpc_service hotfire::formats hotfire::core gRPC::grpc++
                      absl::flags absl::flags_parse absl::flags_usage absl::strings absl::synchronization)

add_executable(hotfire_loadgen hotfire_loadgen.cc)
hotfire_configure_target(hotfire_loadgen)
target_compile_definitions(hotfire_loadgen PRIVATE HOTFIRE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           HOTFIRE_HOTFIRED_PATH="$<TARGET_FILE:hotfired>"
                           HOTFIRE_NOOP_SERVER_PATH="$<TARGET_FILE:hotfire_noop_server>")
target_link_libraries(hotfire_loadgen PRIVATE hotfire::grpc_service hotfire::formats hotfire::server gRPC::grpc++
                      absl::flags absl::flags_parse absl::flags_usage absl::status absl::statusor absl::strings
                      absl::str_format absl::synchronization absl::time)
add_dependencies(hotfire_loadgen hotfired hotfire_noop_server)

# tune_benchmark times hotfire::tune on simulated runs of the reference configuration.
target_link_libraries(tune_benchmark PRIVATE hotfire::tune hotfire::sim hotfire::formats)
target_compile_definitions(tune_benchmark PRIVATE HOTFIRE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# hotfire_recovery_bench: recovery of hotfired --data_dir's open sessions at start
# (docs/durability.md, "Recovery time").
add_executable(hotfire_recovery_bench hotfire_recovery_bench.cc)
hotfire_configure_target(hotfire_recovery_bench)
target_compile_definitions(hotfire_recovery_bench PRIVATE HOTFIRE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(hotfire_recovery_bench PRIVATE hotfire::server hotfire::formats hotfire::core absl::flags
                      absl::flags_parse absl::strings absl::time)

# hotfire_recording_read_bench: read time and peak RSS of an HDF5 recording against the same
# samples in CSV (docs/recordings.md); writes its test files with the HDF5 C API.
add_executable(hotfire_recording_read_bench hotfire_recording_read_bench.cc)
hotfire_configure_target(hotfire_recording_read_bench)
target_link_libraries(hotfire_recording_read_bench PRIVATE hotfire::formats "$<LINK_LIBRARY:HOTFIRE_AS_NEEDED,hotfire::hdf5>" absl::flags
                      absl::flags_parse absl::strings)
