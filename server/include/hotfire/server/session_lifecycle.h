// SessionLifecycle: what happens to hotfired's sessions apart from their clients' calls.
//
// Sweeping, every `sweep_period` (SweepOnce; on a thread of its own after StartSweeping):
//   1. the data directory is looked at: while it refuses writes (data_dir_failing) the server is
//      not ready for new sessions (open ones refuse in-band: docs/durability.md);
//   2. one Housekeeper pass (housekeeper.h): idle sessions expire, closed runs go to the archive,
//      closed runs past their retention are forgotten, the archive's retention holds.
// Draining, at SIGTERM (Drain, on the caller's thread):
//   1. the server stops being ready (readiness false: health NOT_SERVING), then drain_started
//      (the service tells every stream and watcher), and the registry refuses new sessions;
//   2. it waits, polling every `drain_poll`, until no session is open, the drain timeout has
//      passed, or Hurry (a second SIGTERM);
//   3. what is still open is abandoned (SESSION_STATE_ABANDONED) and reported, with whether a
//      stream was still attached: lost, or with a data directory kept in its log for the next
//      start (keep_open_sessions).
// Readiness is one rule: ready = not draining and the data directory not failing; the
// `readiness` event fires on every change, and never turns ready again once draining began.
//
// Time comes from a Clock (clock.h), so tests drive sweeps and drains with a fake one.
// Thread-safe: SweepOnce (one caller at a time: the sweeping thread or a test), Drain and Hurry
// may run on different threads. Events are called with the lifecycle's lock held, in order:
// they must return quickly and not call back into the lifecycle.
#ifndef HOTFIRE_SERVER_SESSION_LIFECYCLE_H_
#define HOTFIRE_SERVER_SESSION_LIFECYCLE_H_

#include <cstdint>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/time.h"
#include "hotfire/archive/run_archive.h"
#include "hotfire/server/clock.h"
#include "hotfire/server/housekeeper.h"
#include "hotfire/server/session_registry.h"

namespace hotfire::server {

struct LifecycleOptions {
  absl::Duration sweep_period = absl::Seconds(1);
  absl::Duration drain_timeout = absl::Minutes(15);  // hotfired --drain_timeout_s; may be infinite
  absl::Duration drain_poll = absl::Milliseconds(200);
  std::string build_version;  // recorded in every archived run (HousekeeperOptions)
  // With a data directory: the sessions open at the end of a drain stay open in their logs and
  // the next start recovers them, so they are kept, not lost.
  bool keep_open_sessions = false;
  // Whether the data directory refuses writes now (FileSessionStore::failing); null: never.
  std::function<bool()> data_dir_failing;
};

// What the lifecycle tells hotfired (each may be empty).
struct LifecycleEvents {
  std::function<void(bool ready)> readiness;               // whether new sessions are welcome
  std::function<void(bool failing)> data_dir;              // the data directory began or stopped refusing writes
  std::function<void(const Housekeeper::Pass&)> swept;     // after every sweep
  std::function<void(absl::Time deadline)> drain_started;  // after readiness went false
};

struct DrainReport {
  enum class End { kAllClosed, kTimedOut, kHurried };
  End end = End::kAllClosed;
  absl::Time deadline;  // start + drain_timeout
  absl::Time ended_at;  // when the wait ended
  // A session still open when the wait ended, abandoned then.
  struct Unfinished {
    std::string tenant;
    std::string session_id;
    std::string run_id;
    int64_t samples_processed = 0;
    int64_t alarms_raised = 0;
    bool attached = false;  // a bench stream was still attached
  };
  std::vector<Unfinished> unfinished;
  bool kept = false;  // the unfinished sessions are kept for the next start (keep_open_sessions)
};

class SessionLifecycle {
 public:
  // `registry`, `archive` and `clock` are not owned and outlive the lifecycle; `archive` may be
  // null (no --data_dir: nothing is archived). The server is taken to be ready at construction.
  SessionLifecycle(SessionRegistry* registry, archive::RunArchive* archive, Clock* clock, LifecycleOptions options,
                   LifecycleEvents events);
  ~SessionLifecycle();  // stops sweeping
  SessionLifecycle(const SessionLifecycle&) = delete;
  SessionLifecycle& operator=(const SessionLifecycle&) = delete;

  // One sweep at the clock's now (what the sweeping thread does every period).
  Housekeeper::Pass SweepOnce();
  // Sweeps every sweep_period on the clock until `stop` is notified (the sweeping thread's loop).
  void RunSweeps(absl::Notification& stop);
  void StartSweeping();  // RunSweeps on a thread of the lifecycle's
  void StopSweeping();   // and its end (idempotent)

  // The drain, start to end (see above). Blocks the caller for up to drain_timeout. Once only.
  DrainReport Drain();
  // Ends Drain's wait now, also before Drain starts (then it does not wait at all). Idempotent.
  void Hurry();

  bool ready() const;

 private:
  void SetReadinessLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  SessionRegistry* const registry_;
  Clock* const clock_;
  const LifecycleOptions options_;
  const LifecycleEvents events_;
  Housekeeper housekeeper_;  // used by SweepOnce only, one caller at a time
  mutable absl::Mutex mu_;
  bool ready_ ABSL_GUARDED_BY(mu_) = true;
  bool draining_ ABSL_GUARDED_BY(mu_) = false;
  bool data_dir_failing_ ABSL_GUARDED_BY(mu_) = false;
  absl::Notification hurry_;  // notified under mu_, once
  absl::Notification stop_sweeping_;  // notified under mu_, once
  std::thread sweeper_;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SESSION_LIFECYCLE_H_
