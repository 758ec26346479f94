#include "hotfire/formats/text_file.h"

#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <utility>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::formats {
namespace {

namespace fs = std::filesystem;

class TextFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/text_file_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(TextFileTest, NothingIsVisibleAtThePathBeforeCommit) {
  const std::string path = dir_ / "out.txt";
  absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(path);
  ASSERT_TRUE(file.ok()) << file.status();
  EXPECT_EQ(file->temp_path(), path + ".tmp." + std::to_string(::getpid()));
  file->Write("hello ");
  file->Write("world\n");
  EXPECT_FALSE(fs::exists(path));
  EXPECT_TRUE(fs::exists(file->temp_path()));
  ASSERT_TRUE(file->Commit().ok());
  EXPECT_FALSE(fs::exists(file->temp_path()));
  EXPECT_EQ(*ReadTextFile(path), "hello world\n");
}

TEST_F(TextFileTest, CommitReplacesAnExistingFile) {
  const std::string path = dir_ / "out.txt";
  ASSERT_TRUE(WriteTextFileAtomically(path, "old").ok());
  ASSERT_TRUE(WriteTextFileAtomically(path, "new").ok());
  EXPECT_EQ(*ReadTextFile(path), "new");
}

TEST_F(TextFileTest, DestroyingWithoutCommitRemovesTheTemporaryAndKeepsTheOldFile) {
  const std::string path = dir_ / "out.txt";
  ASSERT_TRUE(WriteTextFileAtomically(path, "old").ok());
  {
    absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(path);
    ASSERT_TRUE(file.ok());
    file->Write("partial");
  }
  EXPECT_EQ(*ReadTextFile(path), "old");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

TEST_F(TextFileTest, MovedFromFileDoesNotRemoveTheTemporary) {
  const std::string path = dir_ / "out.txt";
  absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(path);
  ASSERT_TRUE(file.ok());
  AtomicTextFile moved = std::move(*file);
  file = absl::UnknownError("reset");  // destroys the moved-from object
  moved.Write("kept");
  ASSERT_TRUE(moved.Commit().ok());
  EXPECT_EQ(*ReadTextFile(path), "kept");
}

TEST_F(TextFileTest, SecondCommitIsFailedPrecondition) {
  absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(dir_ / "out.txt");
  ASSERT_TRUE(file.ok());
  ASSERT_TRUE(file->Commit().ok());
  EXPECT_EQ(file->Commit().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(TextFileTest, AbandonRemovesTheTemporaryAndCommitThenFails) {
  const std::string path = dir_ / "out.txt";
  absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(path);
  ASSERT_TRUE(file.ok());
  file->Abandon();
  EXPECT_TRUE(fs::is_empty(dir_));
  EXPECT_EQ(file->Commit().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_FALSE(fs::exists(path));
}

TEST_F(TextFileTest, CreateInMissingDirectoryIsNotFoundNamingThePath) {
  const std::string path = dir_ / "missing" / "out.txt";
  absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(path);
  ASSERT_FALSE(file.ok());
  EXPECT_EQ(file.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(file.status().message()), ::testing::HasSubstr(path));
}

TEST_F(TextFileTest, FailedRenameLeavesNoTemporary) {
  fs::create_directory(dir_ / "target");
  const absl::Status status = WriteTextFileAtomically(dir_ / "target", "data");
  EXPECT_FALSE(status.ok());
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

TEST_F(TextFileTest, FailedWriteIsReportedByCommitAndLeavesNothing) {
  // A file-size limit makes the writes fail with EFBIG (SIGXFSZ ignored), like a full disk.
  rlimit old_limit{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit limit = old_limit;
  limit.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
  absl::Status status;
  {
    absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(dir_ / "big.txt");
    if (file.ok()) {
      file->Write(std::string(1 << 20, 'x'));
      status = file->Commit();
    } else {
      status = file.status();
    }
  }
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &old_limit), 0);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_FALSE(status.ok());
  EXPECT_THAT(std::string(status.message()), ::testing::HasSubstr("cannot write"));
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(TextFileTest, ReadsBytesUnchanged) {
  const std::string path = dir_ / "bytes";
  const std::string bytes("a\r\nb\0c\xff", 7);
  ASSERT_TRUE(WriteTextFileAtomically(path, bytes).ok());
  EXPECT_EQ(*ReadTextFile(path), bytes);
}

TEST_F(TextFileTest, ReadingMissingFileIsNotFound) {
  EXPECT_EQ(ReadTextFile(dir_ / "nope").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace hotfire::formats
