// One session's log file on disk: the append-only writer with its fsync policy, and the
// reader used for recovery. The byte layout is record_codec.h's; docs/durability.md explains
// the choices.
//
// hotfired appends each accepted input to its session's log before it sends the outputs or
// the acknowledgement for it. What an acknowledged input survives depends on FsyncPolicy:
//   batch       every Append returns only after fdatasync(2): nothing acknowledged is lost,
//               even on power loss. Costs one device flush per append.
//   interval:N  Append syncs when the last sync is older than N, and the caller calls
//               SyncIfDue periodically (period P): on power loss or a kernel crash, up to
//               N + P of acknowledged inputs can be lost; on a crash of hotfired alone
//               (SIGKILL, abort) nothing is, because write(2) had already put it in the page
//               cache, which the kernel writes back anyway.
//   none        never syncs (except on Close and destruction): a process crash loses nothing,
//               a power loss whatever the kernel had not written back (by default up to about
//               30 s, vm.dirty_expire_centisecs).
// In every mode a failed Append leaves no part of its record in the file, so the log always
// decodes to whole records.
//
// Sizes and offsets are in bytes; intervals are absl::Duration; times are absl::Now()'s clock.
#ifndef HOTFIRE_JOURNAL_LOG_FILE_H_
#define HOTFIRE_JOURNAL_LOG_FILE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "hotfire/journal/record_codec.h"

namespace hotfire::journal {

enum class FsyncMode { kBatch, kInterval, kNone };

// When LogWriter makes appended records durable (see the table above). A plain value.
struct FsyncPolicy {
  FsyncMode mode = FsyncMode::kBatch;
  absl::Duration interval = absl::Milliseconds(50);  // kInterval only; 1 ms to 60 s

  static constexpr absl::Duration kMinInterval = absl::Milliseconds(1);
  static constexpr absl::Duration kMaxInterval = absl::Seconds(60);

  // "batch", "none", "interval:<duration>" (an Abseil duration: "interval:50ms",
  // "interval:1.5s") or "interval:<whole milliseconds>" ("interval:50"). INVALID_ARGUMENT
  // otherwise, listing the accepted forms, or naming the bounds when the interval is outside
  // 1 ms to 60 s.
  static absl::StatusOr<FsyncPolicy> Parse(std::string_view text);
  // The form Parse reads: "batch", "none", "interval:50ms" (absl::FormatDuration).
  std::string ToString() const;
};

// Test seam for failures a test cannot easily cause for real (EIO) or wants at an exact byte:
// the writer's own write and sync calls behave as if they failed. See InjectFaultForTesting.
struct WriteFaultForTesting {
  int write_errno = 0;  // 0: writes are not touched
  // With write_errno: the file cannot grow past this size. A write that would cross it writes
  // up to it (a short write, as when a disk fills) and the next write fails with write_errno.
  int64_t fail_past_bytes = 0;
  int sync_errno = 0;      // not 0: fdatasync fails with it
  int truncate_errno = 0;  // not 0: the cut after a failed Append fails with it
};

// Appends framed records to one log file. Not copyable or movable (held by unique_ptr).
// Thread-compatible: the caller serialises every call, SyncIfDue from a periodic task
// included. Blocking I/O: not for a gRPC reaction's thread.
class LogWriter {
 public:
  // Creates a new log at `path` (O_EXCL: ALREADY_EXISTS if there is a file there; NOT_FOUND if
  // its directory does not exist), writes kFileHeader, and fsyncs the file and its directory,
  // so that the new name survives a power loss. On any failure the new file is removed again.
  static absl::StatusOr<std::unique_ptr<LogWriter>> Create(const std::string& path, FsyncPolicy policy);

  // Recovery: opens the existing log at `path`, cuts it to `good_bytes` (DecodedLog::good_bytes
  // of ReadLog: the end of its last good record, so a bad tail goes), fsyncs it and its
  // directory, and appends after it. good_bytes 0 (an empty file or a torn header) writes the
  // header again. INVALID_ARGUMENT for good_bytes < 0, inside the header (1 to 7), past the end
  // of the file, or 0 for a file with a whole header (which would discard the log); DATA_LOSS if
  // the file starts neither with kFileHeader nor with a prefix of it. It syncs even when there
  // is nothing to cut: what the crashed process wrote may still be only in the page cache.
  static absl::StatusOr<std::unique_ptr<LogWriter>> OpenForAppend(const std::string& path, int64_t good_bytes,
                                                                 FsyncPolicy policy);

  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;
  // Syncs if dirty (errors ignored: call Close to see them) and closes.
  ~LogWriter();

  // Writes one framed record (EncodeRecord(payload)) at the end of the log, then syncs as the
  // policy says. On any failure (a write or fdatasync error, a short write) the file is cut
  // back to its size before this record, bytes() is unchanged, and the error names the path,
  // the call and strerror:
  //   RESOURCE_EXHAUSTED  ENOSPC or EDQUOT, from write or fdatasync
  //   INTERNAL            another write error (EIO, EFBIG...)
  //   DATA_LOSS           another fdatasync error: besides this record, records appended since
  //                       the last successful sync may not be on the device (kInterval, kNone)
  //   INVALID_ARGUMENT    payload above kMaxRecordBytes (nothing written)
  //   FAILED_PRECONDITION after Close
  // A later Append may succeed (when space is returned) and the log stays valid. If cutting the
  // record off fails as well, the next Append retries the cut first and fails if it still fails.
  absl::Status Append(std::string_view payload);
  // The same with the frame already encoded (AppendRecord of one payload), for a caller that
  // keeps the frame too (the group commit hands it to the CommitLog). INVALID_ARGUMENT for bytes
  // that cannot be one frame (shorter than a frame header, or a payload above kMaxRecordBytes).
  absl::Status AppendFrame(std::string_view frame);

  // kInterval: fdatasync if dirty and the last sync is at least the interval before `now`. A
  // caller that calls it every P bounds the loss window by interval + P. No-op for the other
  // modes. Errors as Append's fdatasync ones.
  absl::Status SyncIfDue(absl::Time now);

  // fdatasync now if dirty, whatever the policy.
  absl::Status Sync();

  // Group commit: the fdatasync waited for on another thread than the appends, without the lock
  // the caller holds around this writer. Under that lock, BeginSync says what is written now;
  // WaitForDisk (no lock: it only reads the ticket) waits for it to reach the device; under the
  // lock again, EndSync records an OK sync (the writer stays dirty if records were appended
  // meanwhile). The file stays open while a ticket is out only if the caller keeps the writer
  // alive until EndSync (it closes in its destructor).
  struct SyncTicket {
    int fd = -1;
    int64_t bytes = 0;  // bytes() at BeginSync: what an OK wait makes durable
    std::string path;
    int fault_errno = 0;  // InjectFaultForTesting's sync_errno
  };
  SyncTicket BeginSync() const { return SyncTicket{fd_, bytes_, path_, fault_.sync_errno}; }
  // DATA_LOSS (or RESOURCE_EXHAUSTED for ENOSPC/EDQUOT) naming the path and strerror.
  static absl::Status WaitForDisk(const SyncTicket& ticket);
  void EndSync(const SyncTicket& ticket, const absl::Status& waited);

  // Syncs if dirty and closes the file; later calls fail with FAILED_PRECONDITION. Idempotent.
  absl::Status Close();

  int64_t bytes() const { return bytes_; }  // the file's size: the header and the good records
  const std::string& path() const { return path_; }
  bool dirty() const { return dirty_; }  // records written since the last successful sync
  int64_t syncs() const { return syncs_; }  // successful fdatasync calls since opening
  const FsyncPolicy& policy() const { return policy_; }

  // Makes this writer's own write/fdatasync calls fail as `fault` says, until called again with
  // a default WriteFaultForTesting. For tests only.
  void InjectFaultForTesting(const WriteFaultForTesting& fault) { fault_ = fault; }

 private:
  LogWriter(std::string path, int fd, int64_t bytes, FsyncPolicy policy);

  int WriteAt(std::string_view data, int64_t offset);  // 0 or an errno
  int DataSync();                                       // 0 or an errno
  int CutTo(int64_t size);                              // ftruncate: 0 or an errno
  absl::Status SyncAt(absl::Time now);
  absl::Status WriteFrame(std::string_view frame);  // Append's write and policy sync
  // Cuts the file back to bytes_ and returns the error for a failed write or fdatasync.
  absl::Status FailAppend(bool in_sync, int error, int64_t frame_bytes);

  std::string path_;
  int fd_;
  int64_t bytes_;
  FsyncPolicy policy_;
  bool dirty_ = false;
  bool needs_cut_ = false;  // a failed Append's bytes may remain past bytes_
  absl::Time last_sync_;
  int64_t syncs_ = 0;
  std::string frame_;  // reused for each record's frame
  WriteFaultForTesting fault_;
};

// Reads the whole log at `path` and decodes it (DecodeLog). NOT_FOUND if there is no file;
// RESOURCE_EXHAUSTED if it is larger than max_file_bytes (so a huge or foreign file cannot
// exhaust memory); DecodeLog's errors prefixed with the path. Memory: the file's size, twice.
absl::StatusOr<DecodedLog> ReadLog(const std::string& path, int64_t max_file_bytes);

}  // namespace hotfire::journal

#endif  // HOTFIRE_JOURNAL_LOG_FILE_H_
