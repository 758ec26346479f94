// Recovery at start (hotfired --data_dir; docs/durability.md): every session log in the store is
// read back, its session rebuilt by replaying its inputs (Session::Recover) and adopted by the
// registry under its own id, so that clients resume exactly as after a broken stream.
//
// Call once, before the server serves.
#ifndef HOTFIRE_SERVER_SESSION_RECOVERY_H_
#define HOTFIRE_SERVER_SESSION_RECOVERY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "hotfire/server/file_session_store.h"
#include "hotfire/server/session_limits.h"
#include "hotfire/server/session_registry.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

struct RecoveredSession {
  std::string session_id;
  std::string tenant;
  std::string run_id;
  v1::SessionState state = v1::SESSION_STATE_UNSPECIFIED;
  int64_t records = 0;
  int64_t samples_processed = 0;
  int64_t cut_bytes = 0;     // a bad tail cut at the last good record
  std::string tail_problem;  // what was wrong with it
  absl::Status status;       // not OK: the session could not be rebuilt (the log is kept)
};

struct RecoveryReport {
  std::vector<RecoveredSession> sessions;
  std::vector<std::string> unreadable;  // logs moved aside, with why
  double seconds = 0;                   // wall time of the whole recovery
  int64_t log_bytes = 0;                // read, over all logs
  int threads = 0;
};

// Logs are read and replayed on `threads` threads (0: one per core), one log at a time each, so
// memory holds at most `threads` logs at once; sessions are adopted in creation order.
RecoveryReport RecoverSessions(FileSessionStore& store, SessionRegistry& registry, const SessionLimits& limits,
                               absl::Time now, int threads = 0);

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SESSION_RECOVERY_H_
