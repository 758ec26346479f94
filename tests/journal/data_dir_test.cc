#include "hotfire/journal/data_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"

namespace hotfire::journal {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class DataDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/journal_data_dir_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string LockedMessage(pid_t pid) const {
    return absl::StrCat("--data_dir ", dir_, " is locked by another hotfired (pid ", pid, ")");
  }

  std::string dir_;
};

TEST_F(DataDirTest, AcquireLocksTheDirectoryAndWritesOurPid) {
  absl::StatusOr<DataDirLock> lock = DataDirLock::Acquire(dir_);
  ASSERT_TRUE(lock.ok()) << lock.status();
  EXPECT_TRUE(lock->held());
  EXPECT_EQ(lock->dir(), dir_);
  EXPECT_EQ(ReadFile(dir_ + "/LOCK"), absl::StrCat(getpid(), "\n"));
}

// flock belongs to the open file description, so a second open of LOCK conflicts even in the
// same process.
TEST_F(DataDirTest, ASecondAcquireFailsNamingTheHoldersPid) {
  absl::StatusOr<DataDirLock> first = DataDirLock::Acquire(dir_);
  ASSERT_TRUE(first.ok()) << first.status();
  absl::StatusOr<DataDirLock> second = DataDirLock::Acquire(dir_);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(second.status().message(), LockedMessage(getpid()));
  EXPECT_EQ(ReadFile(dir_ + "/LOCK"), absl::StrCat(getpid(), "\n"));  // the holder's pid is kept
}

TEST_F(DataDirTest, TheLockIsReleasedOnDestructionAndTheFileKept) {
  {
    absl::StatusOr<DataDirLock> lock = DataDirLock::Acquire(dir_);
    ASSERT_TRUE(lock.ok()) << lock.status();
  }
  EXPECT_TRUE(std::filesystem::exists(dir_ + "/LOCK"));
  EXPECT_EQ(ReadFile(dir_ + "/LOCK"), "");
  absl::StatusOr<DataDirLock> again = DataDirLock::Acquire(dir_);
  ASSERT_TRUE(again.ok()) << again.status();
}

TEST_F(DataDirTest, AMovedLockStaysHeldByItsNewOwner) {
  absl::StatusOr<DataDirLock> acquired = DataDirLock::Acquire(dir_);
  ASSERT_TRUE(acquired.ok()) << acquired.status();
  {
    DataDirLock moved = std::move(*acquired);
    EXPECT_TRUE(moved.held());
    EXPECT_FALSE(acquired->held());
    acquired = absl::UnknownError("the moved-from lock is destroyed here");  // must not release
    EXPECT_EQ(DataDirLock::Acquire(dir_).status().code(), absl::StatusCode::kFailedPrecondition);

    const std::string other = dir_ + "/other";
    ASSERT_EQ(mkdir(other.c_str(), 0755), 0);
    absl::StatusOr<DataDirLock> other_lock = DataDirLock::Acquire(other);
    ASSERT_TRUE(other_lock.ok()) << other_lock.status();
    moved = std::move(*other_lock);  // move-assigning releases what `moved` held...
    EXPECT_EQ(moved.dir(), other);
    EXPECT_TRUE(DataDirLock::Acquire(dir_).ok());
    EXPECT_EQ(DataDirLock::Acquire(other).status().code(), absl::StatusCode::kFailedPrecondition);  // ...and takes this
  }
  EXPECT_TRUE(DataDirLock::Acquire(dir_).ok());
}

TEST_F(DataDirTest, AnotherProcessIsRefusedWithOurPidAndGetsItOnceReleased) {
  const std::string expected = LockedMessage(getpid());
  // The child reports through its exit code: 0 = refused with exactly `expected`, 1 = acquired,
  // 2 = refused otherwise.
  const auto child_try = [&]() -> int {
    const pid_t child = fork();
    if (child == 0) {
      absl::StatusOr<DataDirLock> lock = DataDirLock::Acquire(dir_);
      if (lock.ok()) _exit(1);
      _exit(lock.status().code() == absl::StatusCode::kFailedPrecondition && lock.status().message() == expected ? 0
                                                                                                                 : 2);
    }
    int status = 0;
    waitpid(child, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  {
    absl::StatusOr<DataDirLock> lock = DataDirLock::Acquire(dir_);
    ASSERT_TRUE(lock.ok()) << lock.status();
    EXPECT_EQ(child_try(), 0);
  }
  EXPECT_EQ(child_try(), 1);
}

// A hotfired killed while holding the lock leaves its pid in LOCK but no lock: the next one
// starts and writes its own pid over it.
TEST_F(DataDirTest, APidLeftByAKilledHolderDoesNotLock) {
  std::ofstream(dir_ + "/LOCK") << "4194303\n";
  absl::StatusOr<DataDirLock> lock = DataDirLock::Acquire(dir_);
  ASSERT_TRUE(lock.ok()) << lock.status();
  EXPECT_EQ(ReadFile(dir_ + "/LOCK"), absl::StrCat(getpid(), "\n"));
}

TEST_F(DataDirTest, AHolderThatHasNotWrittenItsPidYetIsUnknown) {
  const int fd = open((dir_ + "/LOCK").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);
  absl::StatusOr<DataDirLock> lock = DataDirLock::Acquire(dir_);
  ASSERT_FALSE(lock.ok());
  EXPECT_EQ(lock.status().message(),
            absl::StrCat("--data_dir ", dir_, " is locked by another hotfired (pid unknown)"));
  close(fd);
}

TEST_F(DataDirTest, AMissingDirectoryIsNotFound) {
  const std::string missing = dir_ + "/nope";
  absl::StatusOr<DataDirLock> lock = DataDirLock::Acquire(missing);
  ASSERT_FALSE(lock.ok());
  EXPECT_EQ(lock.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(lock.status().message(), absl::StrCat("--data_dir ", missing, ": does not exist"));
}

TEST_F(DataDirTest, AFileInsteadOfADirectoryIsRefused) {
  const std::string file = dir_ + "/a_file";
  std::ofstream(file) << "x";
  absl::StatusOr<DataDirLock> lock = DataDirLock::Acquire(file);
  ASSERT_FALSE(lock.ok());
  EXPECT_EQ(lock.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(lock.status().message(), absl::StrCat("--data_dir ", file, ": is not a directory"));
}

// Root may write anywhere mode bits say not to, but not on a read-only mount: as root the test
// mounts a read-only tmpfs; otherwise a 0555 directory does.
TEST_F(DataDirTest, ADirectoryThatCannotBeWrittenIsPermissionDenied) {
  const std::string target = dir_ + "/ro";
  ASSERT_EQ(mkdir(target.c_str(), 0755), 0);
  bool mounted = false;
  std::string reason = "Permission denied";
  if (geteuid() == 0) {
    if (mount("tmpfs", target.c_str(), "tmpfs", MS_RDONLY, "size=4k") != 0) {
      GTEST_SKIP() << "cannot mount a read-only tmpfs: " << std::strerror(errno);
    }
    mounted = true;
    reason = "Read-only file system";
  } else {
    ASSERT_EQ(chmod(target.c_str(), 0555), 0);
  }
  absl::StatusOr<DataDirLock> lock = DataDirLock::Acquire(target);
  if (mounted) {
    EXPECT_EQ(umount2(target.c_str(), 0), 0) << std::strerror(errno);
  }
  chmod(target.c_str(), 0755);
  ASSERT_FALSE(lock.ok());
  EXPECT_EQ(lock.status().code(), absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(lock.status().message(), absl::StrCat("--data_dir ", target, ": is not writable (", reason, ")"));
}

TEST_F(DataDirTest, FsyncDirectorySyncsAnExistingDirectoryAndNamesAMissingOne) {
  EXPECT_TRUE(FsyncDirectory(dir_).ok());
  const absl::Status missing = FsyncDirectory(dir_ + "/nope");
  EXPECT_EQ(missing.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(missing.message(), absl::StrCat("fsync of directory ", dir_, "/nope: does not exist"));
}

}  // namespace
}  // namespace hotfire::journal
