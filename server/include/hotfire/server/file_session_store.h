// FileSessionStore: the SessionStore of hotfired --data_dir DIR (docs/durability.md). One log
// file per session, DIR/sessions/<session id>.log, of framed, checksummed SessionLogRecords
// (hotfire::journal); DIR/LOCK held while the store is open so that two hotfireds never share
// a directory.
//
// --fsync batch is a group commit: appends return once written, and one syncer thread makes
// them durable, every session's at once with one fdatasync of a commit log (DIR/commit,
// journal/commit_log.h), then tells each journal (SessionJournal::SetSyncedCallback). Create
// first writes back into the session logs whatever a previous life left in the commit log.
//
// At start, every log is read back (Read): a tail that fails its checksum (a torn write at a
// crash) is cut at the last good record and counted; a log that cannot be read at all is moved
// aside (<id>.log.unreadable) and reported, never deleted.
//
// Thread-safe. A journal's lock and the store's are never held together.
#ifndef HOTFIRE_SERVER_FILE_SESSION_STORE_H_
#define HOTFIRE_SERVER_FILE_SESSION_STORE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "hotfire/journal/commit_log.h"
#include "hotfire/journal/data_dir.h"
#include "hotfire/journal/log_file.h"
#include "hotfire/server/session_journal.h"
#include "hotfire/v1/session_log.pb.h"

namespace hotfire::server {

class FileSessionStore final : public SessionStore {
 public:
  // The largest session log Read accepts (a 10-minute 1 kHz run of 3 channels is ~40 MB).
  static constexpr int64_t kMaxLogBytes = int64_t{8} << 30;

  // Takes DIR/LOCK and makes DIR/sessions. Errors name the directory and what is wrong
  // (missing, not a directory, not writable, locked by another hotfired with its pid).
  static absl::StatusOr<std::unique_ptr<FileSessionStore>> Create(const std::string& data_dir,
                                                                  journal::FsyncPolicy policy);

  struct RecoveredLog {
    std::string session_id;                     // from the file name
    std::string path;
    std::vector<v1::SessionLogRecord> records;  // the good ones, in order
    std::string tail_problem;                   // empty: the log ended cleanly
    int64_t cut_bytes = 0;                      // bytes cut from the tail
    std::unique_ptr<SessionJournal> journal;    // appends after the last good record
  };
  // The session logs in the directory (paths), for recovery at start.
  std::vector<std::string> LogPaths() const;
  // One log read back and ready to append to (its bad tail cut). DATA_LOSS naming the path when
  // it cannot be used at all: such a log is moved aside to <path>.unreadable, never deleted.
  // Thread-safe; logs may be read in parallel.
  absl::StatusOr<RecoveredLog> Read(const std::string& path);

  absl::StatusOr<std::unique_ptr<SessionJournal>> Open(const std::string& session_id,
                                                       const v1::SessionLogRecord& create) override;
  void Forget(const std::string& session_id) override;

  // interval:N: syncs the journals whose last sync is older than N (call it every few ms; the
  // loss window on power loss is N plus the call period). No-op for the other policies.
  void SyncDue(absl::Time now);

  struct Stats {
    int64_t records_appended = 0;
    int64_t bytes_appended = 0;
    int64_t append_errors = 0;   // every failed append (ENOSPC, EIO): the input was refused
    int64_t tails_cut = 0;       // logs whose tail was cut at recovery
    int64_t open_journals = 0;
    int64_t group_syncs = 0;     // --fsync batch: logs made durable by a round (each round covers many appends)
    int64_t commits = 0;         // --fsync batch: rounds made durable by one commit-log fdatasync
    int64_t checkpoints = 0;     // commit log emptied (its session logs synced), at 64 MiB or a full disk
    int64_t commit_bytes = 0;    // --fsync batch: session-log bytes the rounds wrote into the commit log
    double commit_seconds = 0;   // --fsync batch: wall time of the rounds' commits (write + fdatasync), s
    double checkpoint_seconds = 0;  // wall time of the checkpoints (every log's fdatasync + the reset), s
  };
  Stats stats() const;
  // True while the last append failed and none succeeded since: health reports NOT_SERVING for
  // new sessions then.
  bool failing() const;

  // What Create wrote back from the commit log a previous life left.
  const journal::CommitLog::RedoReport& redo() const { return redo_; }

  const std::string& data_dir() const { return data_dir_; }
  const journal::FsyncPolicy& policy() const { return policy_; }

  ~FileSessionStore() override;

 private:
  struct Writer;  // a log writer and its lock, shared by a journal and the periodic sync
  class FileJournal;
  FileSessionStore(std::string data_dir, journal::FsyncPolicy policy, journal::DataDirLock lock,
                   std::unique_ptr<journal::CommitLog> commit_log);
  // The commit log is checkpointed past this size, or when a commit fails (a full disk): the logs
  // written into it are synced, then it is emptied.
  static constexpr int64_t kCheckpointBytes = int64_t{64} << 20;
  std::string LogPath(const std::string& session_id) const;
  // A journal over `writer`, whose log holds `records` records.
  std::unique_ptr<SessionJournal> Track(std::unique_ptr<journal::LogWriter> writer, uint64_t records);
  journal::FsyncPolicy WriterPolicy() const;
  void CountAppend(const absl::Status& status, int64_t bytes);
  // Group commit (--fsync batch): the syncer thread, and the queue of writers it is asked to sync.
  void QueueSync(const std::shared_ptr<Writer>& writer);
  void SyncLoop();
  void Checkpoint();  // on the syncer thread, between rounds; timed into stats_.checkpoint_seconds
  void CheckpointLogs();  // what Checkpoint does
  void RequestCheckpoint();  // wakes the syncer for one (an append failed for want of space)

  const std::string data_dir_;
  const std::string sessions_dir_;
  const journal::FsyncPolicy policy_;
  journal::DataDirLock lock_;
  mutable absl::Mutex mu_;
  std::vector<std::weak_ptr<Writer>> writers_ ABSL_GUARDED_BY(mu_);
  Stats stats_ ABSL_GUARDED_BY(mu_);
  bool failing_ ABSL_GUARDED_BY(mu_) = false;

  const bool group_commit_;  // policy_ is kBatch
  absl::Mutex sync_mu_;
  std::vector<std::shared_ptr<Writer>> sync_queue_ ABSL_GUARDED_BY(sync_mu_);
  bool stop_syncer_ ABSL_GUARDED_BY(sync_mu_) = false;
  bool checkpoint_requested_ ABSL_GUARDED_BY(sync_mu_) = false;  // an append found the disk full
  std::thread syncer_;  // runs SyncLoop while group_commit_
  // The syncer thread's own: the commit log, and the writers committed into it since the last
  // checkpoint.
  const std::unique_ptr<journal::CommitLog> commit_log_;
  std::vector<std::shared_ptr<Writer>> touched_;
  journal::CommitLog::RedoReport redo_;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_FILE_SESSION_STORE_H_
