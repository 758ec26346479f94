#include "hotfire/journal/log_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "hotfire/journal/data_dir.h"
#include "pwrite_all.h"

namespace hotfire::journal {

namespace {

constexpr std::string_view kIntervalPrefix = "interval:";
// A frame buffer grown past this by a large record is given back after it.
constexpr size_t kKeptFrameBufferBytes = 1u << 20;

std::string ErrnoText(int e) { return std::strerror(e); }

// Debian's Abseil is built with its own absl::string_view, not std::string_view: convert.
absl::string_view Absl(std::string_view text) { return absl::string_view(text.data(), text.size()); }

bool IsOutOfSpace(int e) { return e == ENOSPC || e == EDQUOT; }

// A failed fdatasync of the log at `path`: what it leaves unknown, and the code a caller acts on.
absl::Status SyncError(const std::string& path, int e) {
  const std::string message = absl::StrCat("session log ", path, ": fdatasync: ", ErrnoText(e),
                                           " (records appended since the last successful sync may not be on "
                                           "the device)");
  return IsOutOfSpace(e) ? absl::ResourceExhaustedError(message) : absl::DataLossError(message);
}

std::string DirectoryOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

using internal::PwriteAll;

int Retrying(int (*call)(int), int fd) {
  int rc;
  do {
    rc = call(fd);
  } while (rc != 0 && errno == EINTR);
  return rc == 0 ? 0 : errno;
}

int Truncate(int fd, int64_t size) {
  int rc;
  do {
    rc = ftruncate(fd, static_cast<off_t>(size));
  } while (rc != 0 && errno == EINTR);
  return rc == 0 ? 0 : errno;
}

absl::Status OpenError(const std::string& path, const char* what, int e) {
  const std::string message = absl::StrCat("session log ", path, ": ", what, ": ", ErrnoText(e));
  switch (e) {
    case ENOENT: return absl::NotFoundError(message);
    case EEXIST: return absl::AlreadyExistsError(message);
    case EACCES:
    case EPERM:
    case EROFS: return absl::PermissionDeniedError(message);
    case ENOSPC:
    case EDQUOT: return absl::ResourceExhaustedError(message);
    default: return absl::InternalError(message);
  }
}

}  // namespace

// --- FsyncPolicy ----------------------------------------------------------------------------

absl::StatusOr<FsyncPolicy> FsyncPolicy::Parse(std::string_view text) {
  FsyncPolicy policy;
  if (text == "batch") return policy;
  if (text == "none") {
    policy.mode = FsyncMode::kNone;
    return policy;
  }
  const auto bad_form = [&] {
    return absl::InvalidArgumentError(
        absl::StrCat("fsync policy \"", Absl(text),
                     "\": expected batch, none, interval:<duration> (e.g. interval:50ms) or "
                     "interval:<milliseconds> (e.g. interval:50)"));
  };
  if (!absl::StartsWith(Absl(text), Absl(kIntervalPrefix))) return bad_form();
  const std::string_view value = text.substr(kIntervalPrefix.size());
  if (value.empty()) return bad_form();
  absl::Duration interval;
  if (std::all_of(value.begin(), value.end(), [](char c) { return absl::ascii_isdigit(c); })) {
    int64_t ms = 0;
    if (!absl::SimpleAtoi(Absl(value), &ms)) return bad_form();  // too many digits
    interval = absl::Milliseconds(ms);
  } else if (!absl::ParseDuration(Absl(value), &interval)) {
    return bad_form();
  }
  if (interval < kMinInterval || interval > kMaxInterval) {
    return absl::InvalidArgumentError(absl::StrCat(
        "fsync policy \"", Absl(text), "\": the interval must be from ", absl::ToInt64Milliseconds(kMinInterval),
        "ms to ", absl::ToInt64Seconds(kMaxInterval), "s, got ", absl::FormatDuration(interval)));
  }
  policy.mode = FsyncMode::kInterval;
  policy.interval = interval;
  return policy;
}

std::string FsyncPolicy::ToString() const {
  switch (mode) {
    case FsyncMode::kBatch: return "batch";
    case FsyncMode::kNone: return "none";
    case FsyncMode::kInterval: return absl::StrCat(Absl(kIntervalPrefix), absl::FormatDuration(interval));
  }
  return "unknown";
}

// --- LogWriter ------------------------------------------------------------------------------

LogWriter::LogWriter(std::string path, int fd, int64_t bytes, FsyncPolicy policy)
    : path_(std::move(path)), fd_(fd), bytes_(bytes), policy_(policy), last_sync_(absl::Now()) {}

absl::StatusOr<std::unique_ptr<LogWriter>> LogWriter::Create(const std::string& path, FsyncPolicy policy) {
  // 0600: the inputs of every tenant's sessions; hotfired is their only reader.
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return OpenError(path, "create", errno);
  const auto fail = [&](absl::Status status) {
    close(fd);
    unlink(path.c_str());
    return status;
  };
  if (const int e = PwriteAll(fd, kFileHeader, 0); e != 0) return fail(OpenError(path, "write header", e));
  // fsync, not fdatasync: the file is new, its size and inode must reach the device too.
  if (const int e = Retrying(fsync, fd); e != 0) return fail(OpenError(path, "fsync", e));
  if (absl::Status s = FsyncDirectory(DirectoryOf(path)); !s.ok()) {
    return fail(absl::Status(s.code(), absl::StrCat("session log ", path, ": ", s.message())));
  }
  return std::unique_ptr<LogWriter>(new LogWriter(path, fd, kFileHeaderBytes, policy));
}

absl::StatusOr<std::unique_ptr<LogWriter>> LogWriter::OpenForAppend(const std::string& path, int64_t good_bytes,
                                                                   FsyncPolicy policy) {
  const std::string where = absl::StrCat("session log ", path, ": ");
  if (good_bytes < 0) return absl::InvalidArgumentError(absl::StrCat(where, "good_bytes ", good_bytes, " is negative"));
  if (good_bytes > 0 && good_bytes < kFileHeaderBytes) {
    return absl::InvalidArgumentError(absl::StrCat(where, "good_bytes ", good_bytes, " is inside the ",
                                                   kFileHeaderBytes, "-byte file header (0 starts the log again)"));
  }
  const int fd = open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return OpenError(path, "open", errno);
  const auto fail = [&](absl::Status status) {
    close(fd);
    return status;
  };
  struct stat st;
  if (fstat(fd, &st) != 0) return fail(OpenError(path, "fstat", errno));
  if (good_bytes > st.st_size) {
    return fail(absl::InvalidArgumentError(
        absl::StrCat(where, "good_bytes ", good_bytes, " is past the end of the file (", st.st_size, " bytes)")));
  }
  // What is cut must be a bad tail: with good_bytes >= 8 the file keeps its whole header (a
  // shorter file failed the check above); with 0, the file must be empty or a torn header, never
  // a log someone passed 0 for by mistake.
  char header[kFileHeader.size()];
  ssize_t n;
  do {
    n = pread(fd, header, sizeof(header), 0);
  } while (n < 0 && errno == EINTR);
  if (n < 0) return fail(OpenError(path, "read header", errno));
  const std::string_view start(header, static_cast<size_t>(n));
  const bool whole_header = start == kFileHeader;
  const bool torn_header = start.size() < kFileHeader.size() && kFileHeader.substr(0, start.size()) == start;
  if (!whole_header && !torn_header) {
    return fail(absl::DataLossError(absl::StrCat(where, "does not start with the session-log header")));
  }
  if (good_bytes == 0 && whole_header) {
    return fail(absl::InvalidArgumentError(absl::StrCat(
        where, "good_bytes 0 would discard a log with a whole header (", st.st_size,
        " bytes); pass the good_bytes ReadLog found")));
  }
  if (good_bytes != st.st_size) {
    if (const int e = Truncate(fd, good_bytes); e != 0) return fail(OpenError(path, "ftruncate", e));
  }
  int64_t bytes = good_bytes;
  if (good_bytes == 0) {
    if (const int e = PwriteAll(fd, kFileHeader, 0); e != 0) return fail(OpenError(path, "write header", e));
    bytes = kFileHeaderBytes;
  }
  if (const int e = Retrying(fsync, fd); e != 0) return fail(OpenError(path, "fsync", e));
  if (absl::Status s = FsyncDirectory(DirectoryOf(path)); !s.ok()) {
    return fail(absl::Status(s.code(), absl::StrCat(where, s.message())));
  }
  return std::unique_ptr<LogWriter>(new LogWriter(path, fd, bytes, policy));
}

LogWriter::~LogWriter() {
  if (fd_ < 0) return;
  if (dirty_) (void)DataSync();
  close(fd_);
}

int LogWriter::WriteAt(std::string_view data, int64_t offset) {
  if (fault_.write_errno != 0) {
    if (offset >= fault_.fail_past_bytes) return fault_.write_errno;
    const int64_t room = fault_.fail_past_bytes - offset;
    if (static_cast<int64_t>(data.size()) > room) {
      // The short write a filling disk gives, then the error on the next call.
      if (const int e = PwriteAll(fd_, data.substr(0, static_cast<size_t>(room)), offset); e != 0) return e;
      return fault_.write_errno;
    }
  }
  return PwriteAll(fd_, data, offset);
}

int LogWriter::CutTo(int64_t size) {
  if (fault_.truncate_errno != 0) return fault_.truncate_errno;
  return Truncate(fd_, size);
}

int LogWriter::DataSync() {
  if (fault_.sync_errno != 0) return fault_.sync_errno;
  return Retrying(fdatasync, fd_);
}

absl::Status LogWriter::FailAppend(bool in_sync, int error, int64_t frame_bytes) {
  std::string message = absl::StrCat("session log ", path_, ": append of a ", frame_bytes, "-byte record at byte ",
                                     bytes_, ": ", in_sync ? "fdatasync" : "write", ": ", ErrnoText(error));
  if (const int e = CutTo(bytes_); e != 0) {
    needs_cut_ = true;
    absl::StrAppend(&message, "; cutting the partial record off failed too (ftruncate: ", ErrnoText(e),
                    "), the next append retries it");
  }
  if (IsOutOfSpace(error)) return absl::ResourceExhaustedError(message);
  if (in_sync) {
    absl::StrAppend(&message, " (records appended since the last successful sync may not be on the device)");
    return absl::DataLossError(message);
  }
  return absl::InternalError(message);
}

absl::Status LogWriter::Append(std::string_view payload) {
  if (fd_ < 0) return absl::FailedPreconditionError(absl::StrCat("session log ", path_, ": append after Close"));
  if (payload.size() > kMaxRecordBytes) {
    return absl::InvalidArgumentError(absl::StrCat("session log ", path_, ": a record of ", payload.size(),
                                                   " bytes is above the limit of ", kMaxRecordBytes, " bytes"));
  }
  if (needs_cut_) {
    if (const int e = CutTo(bytes_); e != 0) {
      return absl::InternalError(absl::StrCat("session log ", path_,
                                              ": cutting a failed append's partial record off at byte ", bytes_,
                                              " failed again (ftruncate: ", ErrnoText(e), ")"));
    }
    needs_cut_ = false;
  }
  frame_.clear();
  AppendRecord(payload, &frame_);
  absl::Status status = WriteFrame(frame_);
  if (frame_.capacity() > kKeptFrameBufferBytes) std::string().swap(frame_);
  return status;
}

absl::Status LogWriter::AppendFrame(std::string_view frame) {
  if (fd_ < 0) return absl::FailedPreconditionError(absl::StrCat("session log ", path_, ": append after Close"));
  if (frame.size() < static_cast<size_t>(kFrameHeaderBytes) ||
      frame.size() - kFrameHeaderBytes > kMaxRecordBytes) {
    return absl::InvalidArgumentError(absl::StrCat("session log ", path_, ": a frame of ", frame.size(),
                                                   " bytes is not one record of at most ", kMaxRecordBytes,
                                                   " bytes"));
  }
  if (needs_cut_) {
    if (const int e = CutTo(bytes_); e != 0) {
      return absl::InternalError(absl::StrCat("session log ", path_,
                                              ": cutting a failed append's partial record off at byte ", bytes_,
                                              " failed again (ftruncate: ", ErrnoText(e), ")"));
    }
    needs_cut_ = false;
  }
  return WriteFrame(frame);
}

absl::Status LogWriter::WriteFrame(std::string_view frame) {
  const int64_t frame_bytes = static_cast<int64_t>(frame.size());
  // pwrite at bytes_, not write at the file offset: whatever a failed append left behind is
  // then always past the end of the good records, and the next record goes over it.
  const int write_error = WriteAt(frame, bytes_);
  if (write_error != 0) return FailAppend(/*in_sync=*/false, write_error, frame_bytes);
  dirty_ = true;
  const absl::Time now = absl::Now();
  const bool sync = policy_.mode == FsyncMode::kBatch ||
                    (policy_.mode == FsyncMode::kInterval && now - last_sync_ >= policy_.interval);
  if (sync) {
    if (const int e = DataSync(); e != 0) return FailAppend(/*in_sync=*/true, e, frame_bytes);
    dirty_ = false;
    last_sync_ = now;
    ++syncs_;
  }
  bytes_ += frame_bytes;
  return absl::OkStatus();
}

absl::Status LogWriter::SyncAt(absl::Time now) {
  if (fd_ < 0) return absl::FailedPreconditionError(absl::StrCat("session log ", path_, ": sync after Close"));
  if (!dirty_) return absl::OkStatus();
  if (const int e = DataSync(); e != 0) return SyncError(path_, e);
  dirty_ = false;
  last_sync_ = now;
  ++syncs_;
  return absl::OkStatus();
}

absl::Status LogWriter::SyncIfDue(absl::Time now) {
  if (policy_.mode != FsyncMode::kInterval || !dirty_ || fd_ < 0) return absl::OkStatus();
  if (now - last_sync_ < policy_.interval) return absl::OkStatus();
  return SyncAt(now);
}

absl::Status LogWriter::Sync() { return SyncAt(absl::Now()); }

absl::Status LogWriter::WaitForDisk(const SyncTicket& ticket) {
  if (ticket.fd < 0) return absl::FailedPreconditionError(absl::StrCat("session log ", ticket.path, ": sync after Close"));
  const int e = ticket.fault_errno != 0 ? ticket.fault_errno : Retrying(fdatasync, ticket.fd);
  return e == 0 ? absl::OkStatus() : SyncError(ticket.path, e);
}

void LogWriter::EndSync(const SyncTicket& ticket, const absl::Status& waited) {
  if (!waited.ok() || ticket.fd != fd_) return;
  ++syncs_;
  last_sync_ = absl::Now();
  if (bytes_ == ticket.bytes) dirty_ = false;  // else: appended since, still to sync
}

absl::Status LogWriter::Close() {
  if (fd_ < 0) return absl::OkStatus();
  absl::Status status = SyncAt(absl::Now());
  if (close(fd_) != 0 && status.ok()) {
    status = absl::InternalError(absl::StrCat("session log ", path_, ": close: ", ErrnoText(errno)));
  }
  fd_ = -1;
  return status;
}

// --- ReadLog --------------------------------------------------------------------------------

absl::StatusOr<DecodedLog> ReadLog(const std::string& path, int64_t max_file_bytes) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return OpenError(path, "open", errno);
  struct stat st;
  if (fstat(fd, &st) != 0) {
    const int e = errno;
    close(fd);
    return OpenError(path, "fstat", e);
  }
  if (st.st_size > max_file_bytes) {
    close(fd);
    return absl::ResourceExhaustedError(absl::StrCat("session log ", path, ": ", st.st_size,
                                                     " bytes, more than the limit of ", max_file_bytes,
                                                     " bytes to read"));
  }
  std::string bytes(static_cast<size_t>(st.st_size), '\0');
  size_t got = 0;
  while (got < bytes.size()) {
    const ssize_t n = pread(fd, bytes.data() + got, bytes.size() - got, static_cast<off_t>(got));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      close(fd);
      return OpenError(path, "read", e);
    }
    if (n == 0) break;  // cut while we read: decode what is there
    got += static_cast<size_t>(n);
  }
  close(fd);
  bytes.resize(got);
  absl::StatusOr<DecodedLog> log = DecodeLog(bytes);
  if (!log.ok()) {
    return absl::Status(log.status().code(), absl::StrCat("session log ", path, ": ", log.status().message()));
  }
  return log;
}

}  // namespace hotfire::journal
