// hotfired's --data_dir: the lock that keeps a second hotfired from appending to the same
// session logs, and fsync of a directory (what makes a new file's name durable).
//
// The lock is an exclusive flock(2) on DIR/LOCK, which holds the pid of its owner as decimal
// text and a newline (for the message a second instance gets, and for people). flock belongs to
// the open file description, so it is released when the owner's descriptor closes, including
// when the process is killed: a crashed hotfired never leaves a stale lock, and the file itself
// is never deleted (deleting a lock file races with another process that has it open). Two
// Acquire calls in one process conflict like two processes. On NFS, Linux emulates flock with
// byte-range locks; a data dir on NFS is not recommended anyway (see docs/durability.md).
//
// DataDirLock is a move-only handle; one owner uses it (thread-compatible).
#ifndef HOTFIRE_JOURNAL_DATA_DIR_H_
#define HOTFIRE_JOURNAL_DATA_DIR_H_

#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace hotfire::journal {

class DataDirLock {
 public:
  // The lock file's name inside the directory.
  static constexpr char kLockFileName[] = "LOCK";

  // Checks that `dir` exists, is a directory and is writable, then locks DIR/LOCK without
  // waiting and writes our pid into it. Errors name the directory as the flag does:
  //   NOT_FOUND          "--data_dir /x: does not exist"
  //   FAILED_PRECONDITION "--data_dir /x: is not a directory"
  //   PERMISSION_DENIED  "--data_dir /x: is not writable (Read-only file system)"
  //   FAILED_PRECONDITION "--data_dir /x is locked by another hotfired (pid 1234)"
  //                      ("(pid unknown)" if the holder has not written its pid yet)
  //   INTERNAL           any other failure, with the call and strerror
  static absl::StatusOr<DataDirLock> Acquire(const std::string& dir);

  DataDirLock(DataDirLock&& other) noexcept;
  DataDirLock& operator=(DataDirLock&& other) noexcept;
  DataDirLock(const DataDirLock&) = delete;
  DataDirLock& operator=(const DataDirLock&) = delete;
  // Releases the lock (empties the pid, closes the file). A moved-from lock holds nothing.
  ~DataDirLock();

  const std::string& dir() const { return dir_; }
  bool held() const { return fd_ >= 0; }

 private:
  DataDirLock(std::string dir, int fd) : dir_(std::move(dir)), fd_(fd) {}
  void Release();

  std::string dir_;
  int fd_ = -1;
};

// fsync(2) on the directory itself, so that files created, renamed or deleted in it are still
// there (or gone) after a power loss. NOT_FOUND if `dir` does not exist; INTERNAL naming the
// directory and strerror otherwise.
absl::Status FsyncDirectory(const std::string& dir);

}  // namespace hotfire::journal

#endif  // HOTFIRE_JOURNAL_DATA_DIR_H_
