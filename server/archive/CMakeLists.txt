# hotfire::archive: the run archive (docs/archive.md): every closed run's RunExport in an embedded
# SQLite database under hotfired's --data_dir, with its alarm events in a table of their own for
# plain SQL. Protobuf messages and SQLite only: no gRPC; the service wires it in.
hotfire_add_library(archive)
target_link_libraries(hotfire_archive
  PUBLIC hotfire::proto absl::status absl::statusor absl::synchronization absl::time
  PRIVATE SQLite::SQLite3 absl::strings)
