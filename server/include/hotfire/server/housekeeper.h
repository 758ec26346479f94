// Housekeeper: hotfired's periodic upkeep of its sessions, one pass at a time.
//
// Each pass (RunOnce):
//   1. expires sessions idle past the registry's idle_timeout and forgets closed ones past its
//      closed_retention (SessionRegistry::Sweep; with an archive, only runs it holds);
//   2. archives every run that is CLOSED or EXPIRED and not yet in the archive: Session::Export
//      stored by RunArchive::Store, then Session::MarkArchived. A run recovered closed from its
//      log after a restart is stored again harmlessly (Store keeps the first copy). ABANDONED
//      runs are never archived: with a data directory they are kept open for the next start;
//   3. every `retention_period`, and on the first pass, enforces the archive's retention.
// A run the archive refuses (disk full, I/O error) stays in memory and in its log and is tried
// again on the next pass; the pass reports it the first time it fails and once it is stored.
//
// Blocking (SQLite writes wait for fsync): for hotfired's housekeeping thread, never a gRPC
// reaction. Thread-compatible: one caller at a time.
#ifndef HOTFIRE_SERVER_HOUSEKEEPER_H_
#define HOTFIRE_SERVER_HOUSEKEEPER_H_

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/time/time.h"
#include "hotfire/archive/run_archive.h"
#include "hotfire/server/session.h"
#include "hotfire/server/session_registry.h"

namespace hotfire::server {

struct HousekeeperOptions {
  std::string build_version;  // recorded in every archived RunExport
  absl::Duration retention_period = absl::Hours(1);
};

class Housekeeper {
 public:
  // `registry` and `archive` are not owned and outlive the housekeeper; `archive` may be null
  // (no --data_dir: sessions live in memory only and nothing is archived). With an archive, the
  // registry must have been made with forget_only_archived.
  Housekeeper(SessionRegistry* registry, archive::RunArchive* archive, HousekeeperOptions options);

  struct Pass {
    std::vector<std::shared_ptr<Session>> expired;  // expired by this pass
    std::vector<std::shared_ptr<Session>> archived; // stored by this pass
    // Runs the archive refused for the first time (id, why); retried every pass.
    std::vector<std::pair<std::string, absl::Status>> archive_failures;
    bool retention_ran = false;
    absl::StatusOr<int64_t> retention_deleted = int64_t{0};  // runs deleted, when retention_ran
  };
  Pass RunOnce(absl::Time now);

 private:
  SessionRegistry* const registry_;
  archive::RunArchive* const archive_;
  const HousekeeperOptions options_;
  absl::Time next_retention_ = absl::InfinitePast();
  absl::flat_hash_set<std::string> failing_;  // session ids whose Store failed last time
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_HOUSEKEEPER_H_
