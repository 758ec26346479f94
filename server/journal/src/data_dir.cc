#include "hotfire/journal/data_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string_view>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace hotfire::journal {

namespace {

std::string ErrnoText(int e) { return std::strerror(e); }

// The pid in a lock file, or "unknown" when it cannot be read (the holder may be between its
// flock and its write).
std::string ReadPid(int fd) {
  char buffer[32];
  ssize_t n;
  do {
    n = pread(fd, buffer, sizeof(buffer), 0);
  } while (n < 0 && errno == EINTR);
  if (n <= 0) return "unknown";
  const absl::string_view text = absl::StripAsciiWhitespace(absl::string_view(buffer, static_cast<size_t>(n)));
  int64_t pid = 0;
  if (absl::SimpleAtoi(text, &pid) && pid > 0) return absl::StrCat(pid);
  return "unknown";
}

bool WriteAllAt(int fd, std::string_view data, off_t offset) {
  while (!data.empty()) {
    const ssize_t n = pwrite(fd, data.data(), data.size(), offset);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return false;
    if (n == 0) {
      errno = EIO;  // no progress: report it as an I/O error
      return false;
    }
    data.remove_prefix(static_cast<size_t>(n));
    offset += n;
  }
  return true;
}

}  // namespace

absl::StatusOr<DataDirLock> DataDirLock::Acquire(const std::string& dir) {
  const std::string flag = absl::StrCat("--data_dir ", dir);
  struct stat st;
  if (stat(dir.c_str(), &st) != 0) {
    const int e = errno;
    if (e == ENOENT) return absl::NotFoundError(absl::StrCat(flag, ": does not exist"));
    return absl::InternalError(absl::StrCat(flag, ": stat: ", ErrnoText(e)));
  }
  if (!S_ISDIR(st.st_mode)) return absl::FailedPreconditionError(absl::StrCat(flag, ": is not a directory"));
  // access() answers for our real uid and also reports a read-only mount (EROFS), even to root.
  if (access(dir.c_str(), W_OK | X_OK) != 0) {
    return absl::PermissionDeniedError(absl::StrCat(flag, ": is not writable (", ErrnoText(errno), ")"));
  }

  const std::string path = absl::StrCat(dir, "/", kLockFileName);
  const int fd = open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return absl::InternalError(absl::StrCat(flag, ": cannot open ", path, ": ", ErrnoText(errno)));
  int rc;
  do {
    rc = flock(fd, LOCK_EX | LOCK_NB);
  } while (rc != 0 && errno == EINTR);
  if (rc != 0) {
    const int e = errno;
    if (e == EWOULDBLOCK) {
      const std::string pid = ReadPid(fd);
      close(fd);
      return absl::FailedPreconditionError(
          absl::StrCat(flag, " is locked by another hotfired (pid ", pid, ")"));
    }
    close(fd);
    return absl::InternalError(absl::StrCat(flag, ": flock ", path, ": ", ErrnoText(e)));
  }
  // The lock is ours: replace a previous owner's pid with ours.
  const std::string pid = absl::StrCat(getpid(), "\n");
  if (ftruncate(fd, 0) != 0 || !WriteAllAt(fd, pid, 0)) {
    const int e = errno;
    close(fd);
    return absl::InternalError(absl::StrCat(flag, ": cannot write our pid to ", path, ": ", ErrnoText(e)));
  }
  return DataDirLock(dir, fd);
}

DataDirLock::DataDirLock(DataDirLock&& other) noexcept
    : dir_(std::move(other.dir_)), fd_(std::exchange(other.fd_, -1)) {}

DataDirLock& DataDirLock::operator=(DataDirLock&& other) noexcept {
  if (this != &other) {
    Release();
    dir_ = std::move(other.dir_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

DataDirLock::~DataDirLock() { Release(); }

void DataDirLock::Release() {
  if (fd_ < 0) return;
  // Still holding the lock, so no one else is writing the file: leave it without a pid.
  (void)!ftruncate(fd_, 0);
  close(fd_);  // releases the flock
  fd_ = -1;
}

absl::Status FsyncDirectory(const std::string& dir) {
  const int fd = open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    if (e == ENOENT) return absl::NotFoundError(absl::StrCat("fsync of directory ", dir, ": does not exist"));
    return absl::InternalError(absl::StrCat("fsync of directory ", dir, ": open: ", ErrnoText(e)));
  }
  int rc;
  do {
    rc = fsync(fd);
  } while (rc != 0 && errno == EINTR);
  const int e = errno;
  close(fd);
  if (rc != 0) return absl::InternalError(absl::StrCat("fsync of directory ", dir, ": ", ErrnoText(e)));
  return absl::OkStatus();
}

}  // namespace hotfire::journal
