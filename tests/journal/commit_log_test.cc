// CommitLog: the writes of a round, made durable with one fdatasync, and written back into the
// session logs at the next start (Redo), up to a torn tail and skipping logs that are gone.
#include "hotfire/journal/commit_log.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::journal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void WriteFile(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

class CommitLogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / absl::StrCat("hotfire_commit_", ::getpid(), "_",
                                                    ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "logs");
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(CommitLogTest, RedoWritesEveryCommittedWriteBackAndDeletesTheSegments) {
  // The commit log has what two rounds wrote to three session logs (one of them forgotten since).
  {
    absl::StatusOr<std::unique_ptr<CommitLog>> log = CommitLog::Create((dir_ / "commit").string());
    ASSERT_TRUE(log.ok()) << log.status();
    const std::vector<CommitLog::Entry> round1 = {{"a.log", 8, "0123"}, {"b.log", 2, "ADER"}, {"c.log", 0, ""}};
    ASSERT_TRUE((*log)->Commit(round1).ok());
    const std::vector<CommitLog::Entry> round2 = {{"a.log", 12, "4567"}, {"gone.log", 0, "lost"}};
    ASSERT_TRUE((*log)->Commit(round2).ok());
    EXPECT_EQ((*log)->commits(), 2);
  }
  // The session logs as a power loss left them: each lost what was not synced yet.
  WriteFile(dir_ / "logs" / "a.log", "HEADERxx01");
  WriteFile(dir_ / "logs" / "b.log", "HE");
  absl::StatusOr<CommitLog::RedoReport> redo = CommitLog::Redo((dir_ / "commit").string(), (dir_ / "logs").string());
  ASSERT_TRUE(redo.ok()) << redo.status();
  EXPECT_EQ(redo->segments, 1);
  EXPECT_EQ(redo->entries, 3);  // the empty write is not stored
  EXPECT_EQ(redo->skipped, 1);  // gone.log
  EXPECT_EQ(redo->tail_problem, "");
  EXPECT_EQ(ReadFile(dir_ / "logs" / "a.log"), "HEADERxx01234567");
  EXPECT_EQ(ReadFile(dir_ / "logs" / "b.log"), "HEADER");
  EXPECT_FALSE(fs::exists(dir_ / "logs" / "gone.log")) << "a log that is gone is never made again";
  EXPECT_TRUE(fs::is_empty(dir_ / "commit"));
  // Redo again (a crash right after it): nothing left, nothing changes.
  redo = CommitLog::Redo((dir_ / "commit").string(), (dir_ / "logs").string());
  ASSERT_TRUE(redo.ok());
  EXPECT_EQ(redo->segments, 0);
  EXPECT_EQ(ReadFile(dir_ / "logs" / "a.log"), "HEADERxx01234567");
}

TEST_F(CommitLogTest, ATornLastRoundIsNotWrittenBackAndTheRoundsBeforeItAre) {
  WriteFile(dir_ / "logs" / "a.log", "HEADER");
  int64_t after_first = 0;
  {
    absl::StatusOr<std::unique_ptr<CommitLog>> log = CommitLog::Create((dir_ / "commit").string());
    ASSERT_TRUE(log.ok());
    const std::vector<CommitLog::Entry> first = {{"a.log", 6, "one"}};
    ASSERT_TRUE((*log)->Commit(first).ok());
    after_first = (*log)->bytes();
    const std::vector<CommitLog::Entry> second = {{"a.log", 9, "two"}};
    ASSERT_TRUE((*log)->Commit(second).ok());
  }
  // The second round's write was cut by the crash (its fdatasync never returned: never told).
  fs::resize_file(dir_ / "commit" / "1.commit", static_cast<uintmax_t>(after_first + 5));
  absl::StatusOr<CommitLog::RedoReport> redo = CommitLog::Redo((dir_ / "commit").string(), (dir_ / "logs").string());
  ASSERT_TRUE(redo.ok()) << redo.status();
  EXPECT_EQ(redo->entries, 1);
  EXPECT_THAT(redo->tail_problem, HasSubstr("record 1"));
  EXPECT_EQ(ReadFile(dir_ / "logs" / "a.log"), "HEADERone");
}

TEST_F(CommitLogTest, ResetEmptiesTheSegmentSoRedoWritesNothingBack) {
  WriteFile(dir_ / "logs" / "a.log", "HEADER");
  {
    absl::StatusOr<std::unique_ptr<CommitLog>> log = CommitLog::Create((dir_ / "commit").string());
    ASSERT_TRUE(log.ok());
    const std::vector<CommitLog::Entry> round = {{"a.log", 6, "old"}};
    ASSERT_TRUE((*log)->Commit(round).ok());
    EXPECT_GT((*log)->bytes(), 8);
    ASSERT_TRUE((*log)->Reset().ok());  // a.log was synced meanwhile (a checkpoint)
    EXPECT_EQ((*log)->bytes(), 8);
    EXPECT_EQ(fs::file_size(dir_ / "commit" / "1.commit"), 8u);
    const std::vector<CommitLog::Entry> later = {{"a.log", 9, "new"}};
    ASSERT_TRUE((*log)->Commit(later).ok());
  }
  WriteFile(dir_ / "logs" / "a.log", "HEADERold");  // what the checkpoint's sync kept
  absl::StatusOr<CommitLog::RedoReport> redo = CommitLog::Redo((dir_ / "commit").string(), (dir_ / "logs").string());
  ASSERT_TRUE(redo.ok()) << redo.status();
  EXPECT_EQ(redo->entries, 1) << "only the write after the reset";
  EXPECT_EQ(ReadFile(dir_ / "logs" / "a.log"), "HEADERoldnew");
  // A second store on a directory with segments left must redo them first.
  const std::vector<CommitLog::Entry> round = {{"a.log", 0, "x"}};
  {
    absl::StatusOr<std::unique_ptr<CommitLog>> log = CommitLog::Create((dir_ / "commit").string());
    ASSERT_TRUE(log.ok());
    ASSERT_TRUE((*log)->Commit(round).ok());
  }
  EXPECT_EQ(CommitLog::Create((dir_ / "commit").string()).status().code(), absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace hotfire::journal
