// The run archive: every closed, expired or abandoned session's RunExport, kept in an embedded
// SQLite database, DIR/archive.sqlite3 under hotfired's --data_dir, so that bench engineers can
// review a firing's alarms and acknowledgements weeks later, through this API or with plain SQL
// (`sqlite3 archive.sqlite3 "select ..."`; docs/archive.md has the schema and example queries).
//
// The database runs in WAL mode with synchronous=FULL: a Store that returned OK survives a
// power loss, and readers (a `sqlite3 ... ".backup copy.sqlite3"` while hotfired runs) do not
// block the writer. Foreign keys are on, so deleting a run deletes its alarm events.
//
// Schema (version 1; PRAGMA user_version holds the version, migrations in run_archive.cc):
//   runs          one row per run, PRIMARY KEY (tenant, session_id): run_id, bench, operator,
//                 state ('CLOSED', 'EXPIRED', 'ABANDONED'), create_time_ns, close_time_ns
//                 (NULL when the run has no close time), config_sha256, build_version,
//                 close_reason, the summary counts (samples_processed, alarms_raised,
//                 alarms_acknowledged, ...), first_t_ns/last_t_ns, `session` (the serialised
//                 v1.Session, what List returns) and `export` (the serialised v1.RunExport, the
//                 bundle Get returns, byte for byte as stored). Indexes on (tenant,
//                 create_time_ns) and (tenant, bench).
//   alarm_events  one row per AlarmEvent of the run's summary, PRIMARY KEY (tenant, session_id,
//                 event_id), REFERENCES runs ON DELETE CASCADE: kind ('RAISED', 'CLEARED',
//                 'ACKNOWLEDGED'), detector, detector_name, direction, flag, start_ns, end_ns,
//                 decided_ns, episode_event_id, time_ns (wall clock; NULL if unset),
//                 acknowledged_by, note.
// Times: *_time_ns are wall-clock nanoseconds since the Unix epoch (UTC); start_ns, end_ns,
// decided_ns, first_t_ns and last_t_ns are on the run's sample clock, as in the protocol.
// Sizes are bytes.
//
// Thread-safe: one SQLite connection, every call serialised by a mutex. Every call does
// blocking disk I/O (Store and EnforceRetention wait for fsync): not for a gRPC reaction's
// thread. One RunArchive per database: hotfired's --data_dir lock (hotfire::journal) keeps a
// second hotfired away; other processes may read the file with sqlite3 at any time.
#ifndef HOTFIRE_ARCHIVE_RUN_ARCHIVE_H_
#define HOTFIRE_ARCHIVE_RUN_ARCHIVE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "hotfire/v1/session_service.pb.h"

struct sqlite3;

namespace hotfire::archive {

struct ArchiveOptions {
  // EnforceRetention deletes runs closed longer ago than this (> 0).
  absl::Duration max_age = absl::Hours(24 * 365);
  // EnforceRetention then deletes the oldest runs until the pages in use take at most this many
  // bytes (> 0). Freed pages go back to the file system (incremental auto-vacuum).
  int64_t max_bytes = int64_t{10} << 30;
};

class RunArchive {
 public:
  // The database's file name inside the data directory.
  static constexpr char kFileName[] = "archive.sqlite3";
  // The schema version this build writes (PRAGMA user_version).
  static constexpr int kSchemaVersion = 1;
  // List's page sizes: 0 means kDefaultPageSize; larger than kMaxPageSize is clamped to it.
  static constexpr int32_t kDefaultPageSize = 50;
  static constexpr int32_t kMaxPageSize = 500;

  // Opens or creates DIR/archive.sqlite3 (WAL, synchronous=FULL, foreign keys on) and applies
  // the migrations from its PRAGMA user_version up to kSchemaVersion, each in a transaction.
  // Errors name the path:
  //   INVALID_ARGUMENT    max_age or max_bytes not > 0
  //   NOT_FOUND           DIR does not exist; FAILED_PRECONDITION: DIR is not a directory
  //   FAILED_PRECONDITION "DIR/archive.sqlite3: schema version 999 is newer than this build's 1"
  //   DATA_LOSS           the file is not an SQLite database, or is corrupt
  //   INTERNAL            any other SQLite failure, with SQLite's message
  static absl::StatusOr<std::unique_ptr<RunArchive>> Open(const std::string& data_dir, ArchiveOptions options);

  RunArchive(const RunArchive&) = delete;
  RunArchive& operator=(const RunArchive&) = delete;
  ~RunArchive();  // closes the connection (which checkpoints the WAL into the database file)

  // Stores a closed run: run.summary().session() must have a tenant, a session id, a
  // create_time and the state CLOSED, EXPIRED or ABANDONED (INVALID_ARGUMENT naming the field
  // otherwise, or an AlarmEvent id that appears twice). Idempotent on (tenant, session_id): if
  // that run is already stored, nothing is replaced (the first copy stays) and the result is OK.
  // The run and its events are written in one transaction: all or nothing.
  absl::Status Store(const v1::RunExport& run);

  // The run of `tenant` with this session id, as stored. NOT_FOUND "session <id> not found",
  // the same text whether it does not exist or is another tenant's. DATA_LOSS if its stored
  // bundle does not parse.
  absl::StatusOr<v1::RunExport> Get(const std::string& tenant, const std::string& session_id) const;

  struct ListFilter {
    absl::Time from = absl::InfinitePast();  // create_time >= from
    absl::Time to = absl::InfiniteFuture();  // create_time < to
    std::string bench;                       // empty: any
    v1::SessionState state = v1::SESSION_STATE_UNSPECIFIED;  // UNSPECIFIED: any
  };
  struct Page {
    std::vector<v1::Session> sessions;
    std::string next_page_token;  // empty: no more
  };
  // The tenant's runs that pass `filter`, newest first (create_time, then session_id, both
  // descending), at most page_size of them: 0 means kDefaultPageSize, more than kMaxPageSize is
  // clamped to it, a negative one is INVALID_ARGUMENT. page_token: empty for the first page,
  // else the previous Page's next_page_token (opaque; a token not made by List is
  // INVALID_ARGUMENT). Runs stored after a page was read appear on later pages only if they
  // sort after it.
  absl::StatusOr<Page> List(const std::string& tenant, const ListFilter& filter, int32_t page_size,
                            const std::string& page_token) const;

  // Retention, in one transaction: deletes the runs closed before now - max_age (a run without
  // a close time counts from its create_time), then the oldest remaining runs (same order) one
  // at a time until the pages in use take at most max_bytes. Their alarm events go with them.
  // Returns how many runs were deleted.
  absl::StatusOr<int64_t> EnforceRetention(absl::Time now);

  // How many runs are stored (all tenants); -1 if the database cannot be read.
  int64_t run_count() const;

  const std::string& path() const { return path_; }

 private:
  RunArchive(std::string path, sqlite3* db, ArchiveOptions options)
      : path_(std::move(path)), options_(options), db_(db) {}

  const std::string path_;
  const ArchiveOptions options_;
  mutable absl::Mutex mu_;
  sqlite3* const db_ ABSL_PT_GUARDED_BY(mu_);
};

}  // namespace hotfire::archive

#endif  // HOTFIRE_ARCHIVE_RUN_ARCHIVE_H_
