#include "hotfire/journal/commit_log.h"

#include <fcntl.h>
#include <limits.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <map>
#include <system_error>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "hotfire/journal/data_dir.h"
#include "hotfire/journal/log_file.h"
#include "hotfire/journal/record_codec.h"
#include "pwrite_all.h"

namespace hotfire::journal {
namespace {

constexpr char kSuffix[] = ".commit";
// An entry's payload: name length u32le, name, offset u64le, then the bytes.
constexpr size_t kEntryHeaderBytes = 4 + 8;
// Segments are read whole at Redo: a checkpoint keeps them far below this.
constexpr int64_t kMaxSegmentBytes = int64_t{4} << 30;

void PutLe(uint64_t v, int bytes, std::string* out) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}

uint64_t GetLe(std::string_view in, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(static_cast<unsigned char>(in[i])) << (8 * i);
  return v;
}

absl::Status Errno(const std::string& what, int e) {
  const std::string message = absl::StrCat("commit log ", what, ": ", std::strerror(e));
  return e == ENOSPC || e == EDQUOT ? absl::ResourceExhaustedError(message) : absl::InternalError(message);
}

using internal::PwriteAll;

// pwritev until done (IOV_MAX pieces at a time); 0 or an errno.
int PwritevAll(int fd, std::vector<iovec> pieces, int64_t offset) {
  size_t first = 0;
  while (first < pieces.size()) {
    const int count = static_cast<int>(std::min<size_t>(pieces.size() - first, IOV_MAX));
    const ssize_t n = pwritev(fd, pieces.data() + first, count, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    if (n == 0) return EIO;
    offset += n;
    for (size_t left = static_cast<size_t>(n); left > 0;) {  // skip what was written
      iovec& piece = pieces[first];
      const size_t step = std::min(left, piece.iov_len);
      piece.iov_base = static_cast<char*>(piece.iov_base) + step;
      piece.iov_len -= step;
      left -= step;
      if (piece.iov_len == 0) ++first;
    }
    while (first < pieces.size() && pieces[first].iov_len == 0) ++first;
  }
  return 0;
}

int DataSync(int fd, bool full) {
  int rc;
  do {
    rc = full ? fsync(fd) : fdatasync(fd);
  } while (rc != 0 && errno == EINTR);
  return rc == 0 ? 0 : errno;
}

// The segments in `dir`, by number.
std::map<int64_t, std::string> Segments(const std::string& dir) {
  std::map<int64_t, std::string> segments;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(dir, error)) {
    const std::string name = entry.path().filename().string();
    if (name.size() <= std::strlen(kSuffix) || !name.ends_with(kSuffix)) continue;
    int64_t number = 0;
    if (absl::SimpleAtoi(name.substr(0, name.size() - std::strlen(kSuffix)), &number)) {
      segments[number] = entry.path().string();
    }
  }
  return segments;
}

}  // namespace

absl::StatusOr<CommitLog::RedoReport> CommitLog::Redo(const std::string& dir, const std::string& logs_dir) {
  RedoReport report;
  const std::map<int64_t, std::string> segments = Segments(dir);
  std::map<std::string, int> open;  // session log name -> fd
  const auto close_all = [&] {
    for (const auto& [name, fd] : open) close(fd);
  };
  for (const auto& [number, path] : segments) {
    ++report.segments;
    absl::StatusOr<DecodedLog> segment = ReadLog(path, kMaxSegmentBytes);
    if (!segment.ok()) {
      close_all();
      return absl::Status(segment.status().code(), absl::StrCat("commit log: ", segment.status().message()));
    }
    if (!segment->tail_problem.empty()) report.tail_problem = absl::StrCat(path, ": ", segment->tail_problem);
    for (size_t i = 0; i < segment->records.size(); ++i) {
      const std::string_view payload = segment->records[i];
      const uint64_t name_bytes = payload.size() >= 4 ? GetLe(payload, 4) : UINT64_MAX;
      if (name_bytes == UINT64_MAX || payload.size() < kEntryHeaderBytes + name_bytes) {
        close_all();
        return absl::DataLossError(absl::StrCat("commit log ", path, ": record ", i, " is not a write"));
      }
      const std::string name(payload.substr(4, name_bytes));
      const int64_t offset = static_cast<int64_t>(GetLe(payload.substr(4 + name_bytes), 8));
      const std::string_view bytes = payload.substr(kEntryHeaderBytes + name_bytes);
      if (name.empty() || name.find('/') != std::string::npos || name == "." || name == ".." || offset < 0) {
        close_all();
        return absl::DataLossError(absl::StrCat("commit log ", path, ": record ", i, " names no session log"));
      }
      auto it = open.find(name);
      if (it == open.end()) {
        const int fd = ::open(absl::StrCat(logs_dir, "/", name).c_str(), O_WRONLY | O_CLOEXEC);
        if (fd < 0 && errno == ENOENT) {
          ++report.skipped;  // forgotten since
          continue;
        }
        if (fd < 0) {
          const int e = errno;
          close_all();
          return Errno(absl::StrCat("redo: open ", logs_dir, "/", name), e);
        }
        it = open.emplace(name, fd).first;
      }
      if (const int e = PwriteAll(it->second, bytes, offset); e != 0) {
        close_all();
        return Errno(absl::StrCat("redo: write ", logs_dir, "/", name), e);
      }
      ++report.entries;
    }
  }
  for (const auto& [name, fd] : open) {
    if (const int e = DataSync(fd, /*full=*/true); e != 0) {
      close_all();
      return Errno(absl::StrCat("redo: fsync ", logs_dir, "/", name), e);
    }
  }
  close_all();
  if (!open.empty()) {
    if (absl::Status s = FsyncDirectory(logs_dir); !s.ok()) return s;
  }
  // Only now that the logs hold everything: the segments go.
  for (const auto& [number, path] : segments) {
    if (unlink(path.c_str()) != 0 && errno != ENOENT) return Errno(absl::StrCat("redo: unlink ", path), errno);
  }
  if (!segments.empty()) {
    if (absl::Status s = FsyncDirectory(dir); !s.ok()) return s;
  }
  return report;
}

absl::StatusOr<std::unique_ptr<CommitLog>> CommitLog::Create(const std::string& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) return absl::InternalError(absl::StrCat("commit log: cannot make ", dir, ": ", error.message()));
  if (!Segments(dir).empty()) {
    return absl::FailedPreconditionError(absl::StrCat("commit log ", dir, ": segments left (Redo first)"));
  }
  std::unique_ptr<CommitLog> log(new CommitLog(dir, 0, -1));
  if (absl::Status s = log->OpenSegment(1); !s.ok()) return s;
  return log;
}

CommitLog::CommitLog(std::string dir, int64_t number, int fd) : dir_(std::move(dir)), number_(number), fd_(fd) {}

CommitLog::~CommitLog() {
  if (fd_ >= 0) close(fd_);
}

std::string CommitLog::SegmentPath(int64_t number) const { return absl::StrCat(dir_, "/", number, kSuffix); }

absl::Status CommitLog::OpenSegment(int64_t number) {
  const std::string path = SegmentPath(number);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return Errno(absl::StrCat("create ", path), errno);
  if (const int e = PwriteAll(fd, kFileHeader, 0); e != 0) {
    close(fd);
    unlink(path.c_str());
    return Errno(absl::StrCat("write ", path), e);
  }
  if (const int e = DataSync(fd, /*full=*/true); e != 0) {
    close(fd);
    unlink(path.c_str());
    return Errno(absl::StrCat("fsync ", path), e);
  }
  if (absl::Status s = FsyncDirectory(dir_); !s.ok()) {
    close(fd);
    unlink(path.c_str());
    return s;
  }
  if (fd_ >= 0) close(fd_);
  fd_ = fd;
  number_ = number;
  bytes_ = kFileHeaderBytes;
  return absl::OkStatus();
}

absl::Status CommitLog::Commit(std::span<const Entry> entries) {
  // Gathered, not copied: per entry, its frame header and entry header (in buffer_), then its
  // bytes where they are; one pwritev for the round.
  buffer_.clear();
  std::vector<size_t> header_at;
  for (const Entry& entry : entries) {
    if (entry.bytes.empty()) continue;
    header_at.push_back(buffer_.size());
    const size_t frame_start = buffer_.size();
    buffer_.append(kFrameHeaderBytes, '\0');
    PutLe(entry.file.size(), 4, &buffer_);
    buffer_.append(entry.file);
    PutLe(static_cast<uint64_t>(entry.offset), 8, &buffer_);
    const std::string_view entry_header(buffer_.data() + frame_start + kFrameHeaderBytes,
                                        buffer_.size() - frame_start - kFrameHeaderBytes);
    const uint32_t length = static_cast<uint32_t>(entry_header.size() + entry.bytes.size());
    std::string frame_header;
    PutLe(length, 4, &frame_header);
    PutLe(MaskedFrameCrc(length, {entry_header, entry.bytes}), 4, &frame_header);
    buffer_.replace(frame_start, kFrameHeaderBytes, frame_header);
  }
  header_at.push_back(buffer_.size());
  std::vector<iovec> pieces;
  int64_t total = 0;
  size_t k = 0;
  for (const Entry& entry : entries) {
    if (entry.bytes.empty()) continue;
    pieces.push_back({buffer_.data() + header_at[k], header_at[k + 1] - header_at[k]});
    pieces.push_back({const_cast<char*>(entry.bytes.data()), entry.bytes.size()});
    total += static_cast<int64_t>(header_at[k + 1] - header_at[k] + entry.bytes.size());
    ++k;
  }
  if (pieces.empty()) return absl::OkStatus();
  int e = PwritevAll(fd_, pieces, bytes_);
  if (e == 0) e = DataSync(fd_, /*full=*/false);
  if (e != 0) {
    (void)ftruncate(fd_, static_cast<off_t>(bytes_));  // a torn record would end the segment early
    return Errno(absl::StrCat("commit to ", SegmentPath(number_)), e);
  }
  bytes_ += total;
  ++commits_;
  return absl::OkStatus();
}

absl::Status CommitLog::Reset() {
  int e = 0;
  do {
    e = ftruncate(fd_, static_cast<off_t>(kFileHeaderBytes)) == 0 ? 0 : errno;
  } while (e == EINTR);
  if (e == 0) e = DataSync(fd_, /*full=*/true);
  if (e != 0) return Errno(absl::StrCat("reset of ", SegmentPath(number_)), e);
  bytes_ = kFileHeaderBytes;
  return absl::OkStatus();
}

}  // namespace hotfire::journal
