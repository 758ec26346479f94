# hotfire::journal: the file layer of the durable per-session log (docs/durability.md): the
# record framing and its CRC-32C, the append-only writer with its fsync policy, and the lock on
# hotfired's --data_dir. Payloads are opaque bytes here; the session integration links this.
# Plain POSIX I/O and Abseil only: no protobuf, no gRPC.
hotfire_add_library(journal)
target_link_libraries(hotfire_journal
  PUBLIC absl::status absl::statusor absl::time
  PRIVATE absl::strings absl::str_format)
