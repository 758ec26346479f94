# hotfire::client: the bench side of the service. A channel with the token and keepalive
# (connection.h), unary calls (session_client.h) and the sample stream with its resume
# bookkeeping (sample_streamer.h, unacked_batches.h, delivery_cursor.h); whole runs: a recording
# replayed (replay_run.h) and a live run that can outlive its server (kept_run.h, with its pure
# pieces run_history.h and alarm_ledger.h); the pieces replay needs besides (recording_batcher.h,
# replay_pacer.h, backoff.h) are pure and tested without a server.
hotfire_add_library(client)
find_package(Threads REQUIRED)
target_link_libraries(hotfire_client
  PUBLIC hotfire::grpc_service hotfire::formats hotfire::proto hotfire::protocol absl::status absl::statusor absl::time
         absl::synchronization
  PRIVATE absl::strings absl::str_format Threads::Threads)
