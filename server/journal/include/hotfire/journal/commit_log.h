// CommitLog: group commit across many session logs with one fdatasync (hotfired --data_dir
// --fsync batch; docs/durability.md, "Group commit").
//
// Each session log is its own file, and an fdatasync per file costs a device flush each (about
// a millisecond here, and they do not overlap: 4 logs synced one after the other or at once on
// 4 threads took 4-7 times one). So under --fsync batch the bytes a round of appends added to
// every log are also written, as one write, to this log of physical writes, which one
// fdatasync makes durable: the round is then durable although the session logs themselves are
// not synced yet. A segment is framed and checksummed like a session log (record_codec.h); each
// record is one write: the session log's file name, the offset in it, and the bytes.
//
// Checkpoints keep it small: once the caller has fdatasync'ed every session log written into
// the segment, Reset empties it (the caller must not Commit meanwhile). At start, Redo
// (before the session logs are read) writes every entry of every segment back into its session
// log, syncs those logs and deletes the segments: whatever a power loss took from a session
// log's page cache is back, and recovery then reads the session logs as usual. An entry whose
// session log no longer exists (the session was forgotten) is skipped; a torn segment tail
// (the round in progress at the crash, which nobody was told of) ends that segment.
//
// Files: DIR/<n>.commit (one, n = 1, in this design; Redo reads any number). Thread-compatible:
// one syncer thread calls Commit and Reset; Redo is a static call before either.
#ifndef HOTFIRE_JOURNAL_COMMIT_LOG_H_
#define HOTFIRE_JOURNAL_COMMIT_LOG_H_

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace hotfire::journal {

class CommitLog {
 public:
  // One write to a session log: `bytes` at `offset` of `file` (a file name in the logs' directory,
  // no '/').
  struct Entry {
    std::string_view file;
    int64_t offset = 0;
    std::string_view bytes;
  };

  struct RedoReport {
    int segments = 0;       // segments found (and deleted)
    int64_t entries = 0;    // entries written back
    int64_t skipped = 0;    // entries whose session log is gone
    std::string tail_problem;  // the last segment's torn tail, if any (never acknowledged)
  };

  // Writes every entry of every segment in `dir` into its file in `logs_dir`, fsyncs those files
  // and `logs_dir`, then deletes the segments. A missing `dir` is no segment. Errors name the
  // segment or the log and the call (INTERNAL, DATA_LOSS for a segment that is not one).
  static absl::StatusOr<RedoReport> Redo(const std::string& dir, const std::string& logs_dir);

  // A new, empty segment in `dir` (made if missing; call Redo first: segments left there are an
  // error, FAILED_PRECONDITION).
  static absl::StatusOr<std::unique_ptr<CommitLog>> Create(const std::string& dir);

  CommitLog(const CommitLog&) = delete;
  CommitLog& operator=(const CommitLog&) = delete;
  ~CommitLog();

  // Appends one record per entry (empty ones are skipped) in one write, then fdatasync. On error
  // (RESOURCE_EXHAUSTED for ENOSPC/EDQUOT, INTERNAL or DATA_LOSS otherwise) nothing of it counts
  // as durable: the caller syncs the session logs themselves instead. The segment is cut back
  // to its size before, so it stays a clean sequence of records.
  absl::Status Commit(std::span<const Entry> entries);

  // Empties the segment (cut back to its header, synced). Call only once every session log
  // written into it since the last Reset is on disk, and with no Commit running: what it held
  // is then in the session logs themselves. It is also what frees the space a full disk needs.
  absl::Status Reset();

  int64_t bytes() const { return bytes_; }  // of the current segment
  int64_t commits() const { return commits_; }

 private:
  CommitLog(std::string dir, int64_t number, int fd);
  std::string SegmentPath(int64_t number) const;
  absl::Status OpenSegment(int64_t number);

  const std::string dir_;
  int64_t number_;
  int fd_;
  int64_t bytes_ = 0;
  int64_t commits_ = 0;
  std::string buffer_;  // one Commit's frame and entry headers, reused
};

}  // namespace hotfire::journal

#endif  // HOTFIRE_JOURNAL_COMMIT_LOG_H_
