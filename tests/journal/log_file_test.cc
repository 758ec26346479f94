#include "hotfire/journal/log_file.h"

#include <fcntl.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/journal/record_codec.h"

namespace hotfire::journal {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

// Frames built by hand in record_codec_test.cc (CRCs computed offline).
const std::string kAbcFrame("\x03\x00\x00\x00\x01\x95\x73\xaa" "abc", 11);
const std::string kEmptyFrame("\x00\x00\x00\x00\xa6\x7b\x11\x3a", 8);

constexpr int64_t kNoLimit = int64_t{1} << 40;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteFile(const std::string& path, const std::string& bytes, bool append = false) {
  std::ofstream out(path, std::ios::binary | (append ? std::ios::app : std::ios::trunc));
  out << bytes;
}

int64_t FileSize(const std::string& path) { return static_cast<int64_t>(std::filesystem::file_size(path)); }

FsyncPolicy Policy(const std::string& text) { return *FsyncPolicy::Parse(text); }

// --- FsyncPolicy ----------------------------------------------------------------------------

TEST(FsyncPolicyTest, ParsesBatchNoneAndIntervalsWithOrWithoutAUnit) {
  EXPECT_EQ(Policy("batch").mode, FsyncMode::kBatch);
  EXPECT_EQ(Policy("none").mode, FsyncMode::kNone);
  const struct {
    const char* text;
    absl::Duration interval;
  } cases[] = {{"interval:50ms", absl::Milliseconds(50)}, {"interval:50", absl::Milliseconds(50)},
               {"interval:1.5s", absl::Milliseconds(1500)}, {"interval:1", absl::Milliseconds(1)},
               {"interval:1ms", absl::Milliseconds(1)},     {"interval:60s", absl::Seconds(60)},
               {"interval:60000", absl::Seconds(60)},       {"interval:1m", absl::Seconds(60)}};
  for (const auto& c : cases) {
    absl::StatusOr<FsyncPolicy> policy = FsyncPolicy::Parse(c.text);
    ASSERT_TRUE(policy.ok()) << c.text << ": " << policy.status();
    EXPECT_EQ(policy->mode, FsyncMode::kInterval) << c.text;
    EXPECT_EQ(policy->interval, c.interval) << c.text;
  }
}

TEST(FsyncPolicyTest, DefaultIsBatch) {
  EXPECT_EQ(FsyncPolicy().mode, FsyncMode::kBatch);
  EXPECT_EQ(FsyncPolicy().ToString(), "batch");
}

TEST(FsyncPolicyTest, RejectsOtherFormsListingTheAcceptedOnes) {
  for (const char* text : {"", "Batch", "fsync", "always", "interval", "interval:", "interval:fast", "interval: 50",
                           "interval:+50", "interval:50 ms", "interval:99999999999999999999", "batch "}) {
    absl::StatusOr<FsyncPolicy> policy = FsyncPolicy::Parse(text);
    ASSERT_FALSE(policy.ok()) << "\"" << text << "\"";
    EXPECT_EQ(policy.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(policy.status().message(),
              absl::StrCat("fsync policy \"", text,
                           "\": expected batch, none, interval:<duration> (e.g. interval:50ms) or "
                           "interval:<milliseconds> (e.g. interval:50)"));
  }
}

TEST(FsyncPolicyTest, RejectsIntervalsOutsideOneMillisecondToSixtySeconds) {
  const struct {
    const char* text;
    const char* got;
  } cases[] = {{"interval:0", "0"},          {"interval:0ms", "0"},       {"interval:0.5ms", "500us"},
               {"interval:60001", "1m0.001s"}, {"interval:61s", "1m1s"}, {"interval:-5ms", "-5ms"},
               {"interval:inf", "inf"}};
  for (const auto& c : cases) {
    absl::StatusOr<FsyncPolicy> policy = FsyncPolicy::Parse(c.text);
    ASSERT_FALSE(policy.ok()) << c.text;
    EXPECT_EQ(policy.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(policy.status().message(),
              absl::StrCat("fsync policy \"", c.text, "\": the interval must be from 1ms to 60s, got ", c.got));
  }
}

TEST(FsyncPolicyTest, ToStringIsAFormParseReadsBack) {
  for (const char* text : {"batch", "none", "interval:50ms", "interval:1.5s", "interval:1m"}) {
    EXPECT_EQ(Policy(text).ToString(), text);
  }
  EXPECT_EQ(Policy("interval:50").ToString(), "interval:50ms");
  const FsyncPolicy again = Policy(Policy("interval:250").ToString());
  EXPECT_EQ(again.mode, FsyncMode::kInterval);
  EXPECT_EQ(again.interval, absl::Milliseconds(250));
}

// --- LogWriter and ReadLog ------------------------------------------------------------------

class LogFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/journal_log_file_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string Path(const std::string& name) const { return dir_ + "/" + name; }

  std::unique_ptr<LogWriter> MustCreate(const std::string& path, const std::string& policy = "batch") {
    absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::Create(path, Policy(policy));
    EXPECT_TRUE(writer.ok()) << writer.status();
    return writer.ok() ? std::move(*writer) : nullptr;
  }

  std::string dir_;
};

TEST_F(LogFileTest, CreateWritesTheHeaderAlone) {
  const std::string path = Path("s.log");
  std::unique_ptr<LogWriter> writer = MustCreate(path);
  ASSERT_NE(writer, nullptr);
  EXPECT_EQ(ReadFile(path), kFileHeader);
  EXPECT_EQ(writer->bytes(), 8);
  EXPECT_EQ(writer->path(), path);
  EXPECT_FALSE(writer->dirty());
  EXPECT_EQ(std::filesystem::status(path).permissions(),
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
}

TEST_F(LogFileTest, CreateRefusesAnExistingFileAndLeavesIt) {
  const std::string path = Path("s.log");
  WriteFile(path, "someone else's");
  absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::Create(path, FsyncPolicy());
  ASSERT_FALSE(writer.ok());
  EXPECT_EQ(writer.status().code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(writer.status().message(), absl::StrCat("session log ", path, ": create: File exists"));
  EXPECT_EQ(ReadFile(path), "someone else's");
}

TEST_F(LogFileTest, CreateInAMissingDirectoryIsNotFound) {
  const std::string path = Path("no_such_dir/s.log");
  absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::Create(path, FsyncPolicy());
  ASSERT_FALSE(writer.ok());
  EXPECT_EQ(writer.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(writer.status().message(), absl::StrCat("session log ", path, ": create: No such file or directory"));
}

TEST_F(LogFileTest, BatchAppendWritesTheFramesAndSyncsEachOne) {
  const std::string path = Path("s.log");
  std::unique_ptr<LogWriter> writer = MustCreate(path);
  ASSERT_TRUE(writer->Append("abc").ok());
  EXPECT_FALSE(writer->dirty());
  ASSERT_TRUE(writer->Append("").ok());
  EXPECT_EQ(ReadFile(path), std::string(kFileHeader) + kAbcFrame + kEmptyFrame);
  EXPECT_EQ(writer->bytes(), 8 + 11 + 8);
  EXPECT_EQ(writer->syncs(), 2);
  EXPECT_FALSE(writer->dirty());
}

TEST_F(LogFileTest, AppendRefusesARecordAboveTheLimitAndWritesNothing) {
  const std::string path = Path("s.log");
  std::unique_ptr<LogWriter> writer = MustCreate(path);
  const std::string big(kMaxRecordBytes + 1, 'x');
  absl::Status status = writer->Append(big);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(status.message(),
            absl::StrCat("session log ", path, ": a record of 67108865 bytes is above the limit of 67108864 bytes"));
  EXPECT_EQ(FileSize(path), 8);
  EXPECT_EQ(writer->bytes(), 8);
}

TEST_F(LogFileTest, AppendTakesARecordOfExactlyTheLimit) {
  const std::string path = Path("s.log");
  std::unique_ptr<LogWriter> writer = MustCreate(path, "none");
  ASSERT_TRUE(writer->Append(std::string(kMaxRecordBytes, 'x')).ok());
  EXPECT_EQ(writer->bytes(), 8 + 8 + int64_t{kMaxRecordBytes});
  writer.reset();
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  ASSERT_EQ(log->records.size(), 1u);
  EXPECT_EQ(log->records[0].size(), kMaxRecordBytes);
  EXPECT_EQ(log->tail_problem, "");
}

TEST_F(LogFileTest, IntervalPolicyLeavesRecordsDirtyUntilTheIntervalHasPassed) {
  std::unique_ptr<LogWriter> writer = MustCreate(Path("s.log"), "interval:60s");
  const absl::Time start = absl::Now();
  ASSERT_TRUE(writer->Append("a").ok());
  ASSERT_TRUE(writer->Append("b").ok());
  EXPECT_TRUE(writer->dirty());
  EXPECT_EQ(writer->syncs(), 0);
  ASSERT_TRUE(writer->SyncIfDue(start + absl::Seconds(1)).ok());  // not due: created less than 60 s before
  EXPECT_TRUE(writer->dirty());
  ASSERT_TRUE(writer->SyncIfDue(start + absl::Seconds(61)).ok());
  EXPECT_FALSE(writer->dirty());
  EXPECT_EQ(writer->syncs(), 1);
  ASSERT_TRUE(writer->SyncIfDue(start + absl::Seconds(200)).ok());  // clean: nothing to do
  EXPECT_EQ(writer->syncs(), 1);
}

TEST_F(LogFileTest, IntervalPolicySyncsInAppendWhenTheLastSyncIsOlderThanTheInterval) {
  std::unique_ptr<LogWriter> writer = MustCreate(Path("s.log"), "interval:1ms");
  absl::SleepFor(absl::Milliseconds(5));
  ASSERT_TRUE(writer->Append("a").ok());
  EXPECT_FALSE(writer->dirty());
  EXPECT_EQ(writer->syncs(), 1);
}

TEST_F(LogFileTest, NonePolicySyncsOnlyWhenAskedOrClosed) {
  const std::string path = Path("s.log");
  std::unique_ptr<LogWriter> writer = MustCreate(path, "none");
  ASSERT_TRUE(writer->Append("a").ok());
  ASSERT_TRUE(writer->SyncIfDue(absl::Now() + absl::Hours(1)).ok());
  EXPECT_TRUE(writer->dirty());
  EXPECT_EQ(writer->syncs(), 0);
  ASSERT_TRUE(writer->Sync().ok());
  EXPECT_FALSE(writer->dirty());
  ASSERT_TRUE(writer->Append("b").ok());
  ASSERT_TRUE(writer->Close().ok());
  EXPECT_FALSE(writer->dirty());
  EXPECT_EQ(writer->syncs(), 2);
  absl::Status after = writer->Append("c");
  EXPECT_EQ(after.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(after.message(), absl::StrCat("session log ", path, ": append after Close"));
  EXPECT_TRUE(writer->Close().ok());  // idempotent
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("a", "b"));
}

TEST_F(LogFileTest, ReopenedLogAppendsAfterItsRecords) {
  const std::string path = Path("s.log");
  {
    std::unique_ptr<LogWriter> writer = MustCreate(path);
    ASSERT_TRUE(writer->Append("abc").ok());
    ASSERT_TRUE(writer->Append("").ok());
  }
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("abc", ""));
  EXPECT_EQ(log->good_bytes, 27);
  absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::OpenForAppend(path, log->good_bytes, FsyncPolicy());
  ASSERT_TRUE(writer.ok()) << writer.status();
  EXPECT_EQ((*writer)->bytes(), 27);
  ASSERT_TRUE((*writer)->Append("abc").ok());
  writer->reset();
  EXPECT_EQ(ReadFile(path), std::string(kFileHeader) + kAbcFrame + kEmptyFrame + kAbcFrame);
}

// What a SIGKILL in the middle of a write leaves: part of a frame. Recovery keeps the whole
// records, cuts the rest, and the next append follows the last good record.
TEST_F(LogFileTest, OpenForAppendCutsATornTailAndAppendsAfterTheLastGoodRecord) {
  const std::string path = Path("s.log");
  {
    std::unique_ptr<LogWriter> writer = MustCreate(path);
    for (const char* p : {"one", "two", "three"}) ASSERT_TRUE(writer->Append(p).ok());
  }
  const int64_t good = 8 + 11 + 11 + 13;
  WriteFile(path, EncodeRecord("four").substr(0, 10), /*append=*/true);  // 10 of its 12 bytes
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("one", "two", "three"));
  EXPECT_EQ(log->good_bytes, good);
  EXPECT_EQ(log->file_bytes, good + 10);
  EXPECT_EQ(log->tail_problem, "record 3 at byte 43: torn record: 10 of 12 bytes");

  absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::OpenForAppend(path, log->good_bytes, FsyncPolicy());
  ASSERT_TRUE(writer.ok()) << writer.status();
  EXPECT_EQ(FileSize(path), good);
  ASSERT_TRUE((*writer)->Append("four").ok());
  writer->reset();
  log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("one", "two", "three", "four"));
  EXPECT_EQ(log->good_bytes, good + 12);
  EXPECT_EQ(log->file_bytes, good + 12);
  EXPECT_EQ(log->tail_problem, "");
}

// A crash inside Create, before its header was whole: recovery starts the log again.
TEST_F(LogFileTest, OpenForAppendAtZeroWritesTheHeaderAgain) {
  const std::string path = Path("s.log");
  WriteFile(path, "HFL");
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_EQ(log->good_bytes, 0);
  EXPECT_EQ(log->tail_problem, "torn file header: 3 of 8 bytes");
  absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::OpenForAppend(path, 0, FsyncPolicy());
  ASSERT_TRUE(writer.ok()) << writer.status();
  EXPECT_EQ((*writer)->bytes(), 8);
  ASSERT_TRUE((*writer)->Append("abc").ok());
  EXPECT_EQ(ReadFile(path), std::string(kFileHeader) + kAbcFrame);
}

TEST_F(LogFileTest, OpenForAppendRejectsGoodBytesThatCannotBeARecordBoundary) {
  const std::string path = Path("s.log");
  WriteFile(path, std::string(kFileHeader) + kAbcFrame);
  const struct {
    int64_t good_bytes;
    std::string message;
  } cases[] = {{-1, "good_bytes -1 is negative"},
               {5, "good_bytes 5 is inside the 8-byte file header (0 starts the log again)"},
               {20, "good_bytes 20 is past the end of the file (19 bytes)"},
               {0, "good_bytes 0 would discard a log with a whole header (19 bytes); pass the good_bytes "
                   "ReadLog found"}};
  for (const auto& c : cases) {
    absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::OpenForAppend(path, c.good_bytes, FsyncPolicy());
    ASSERT_FALSE(writer.ok()) << c.good_bytes;
    EXPECT_EQ(writer.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(writer.status().message(), absl::StrCat("session log ", path, ": ", c.message));
  }
  EXPECT_EQ(FileSize(path), 19);  // untouched
}

TEST_F(LogFileTest, OpenForAppendRefusesAFileWithoutTheHeader) {
  const std::string path = Path("s.log");
  WriteFile(path, "not a log at all");
  absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::OpenForAppend(path, 8, FsyncPolicy());
  ASSERT_FALSE(writer.ok());
  EXPECT_EQ(writer.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(writer.status().message(),
            absl::StrCat("session log ", path, ": does not start with the session-log header"));
  EXPECT_EQ(ReadFile(path), "not a log at all");
}

TEST_F(LogFileTest, OpenForAppendAtZeroRefusesAFileThatIsNotATornHeader) {
  const std::string path = Path("s.log");
  WriteFile(path, "HFX");
  absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::OpenForAppend(path, 0, FsyncPolicy());
  ASSERT_FALSE(writer.ok());
  EXPECT_EQ(writer.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(ReadFile(path), "HFX");
}

TEST_F(LogFileTest, OpenForAppendAtZeroOfAnEmptyFileStartsTheLog) {
  const std::string path = Path("s.log");
  WriteFile(path, "");
  absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::OpenForAppend(path, 0, FsyncPolicy());
  ASSERT_TRUE(writer.ok()) << writer.status();
  EXPECT_EQ(ReadFile(path), kFileHeader);
}

TEST_F(LogFileTest, OpenForAppendOfAMissingFileIsNotFound) {
  const std::string path = Path("gone.log");
  absl::StatusOr<std::unique_ptr<LogWriter>> writer = LogWriter::OpenForAppend(path, 8, FsyncPolicy());
  ASSERT_FALSE(writer.ok());
  EXPECT_EQ(writer.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(writer.status().message(), absl::StrCat("session log ", path, ": open: No such file or directory"));
}

// --- failures, injected ---------------------------------------------------------------------

struct InjectedWriteCase {
  int error;
  absl::StatusCode code;
  const char* text;
};

class InjectedWriteFailureTest : public LogFileTest, public ::testing::WithParamInterface<InjectedWriteCase> {};

// The disk fills 5 bytes into the record's frame: a short write, then the error. The record is
// cut off again, bytes() does not move, and once there is room the same append succeeds.
TEST_P(InjectedWriteFailureTest, LeavesNoPartOfTheRecordAndALaterAppendSucceeds) {
  const std::string path = Path("s.log");
  std::unique_ptr<LogWriter> writer = MustCreate(path);
  ASSERT_TRUE(writer->Append("abc").ok());
  ASSERT_TRUE(writer->Append("").ok());
  const std::string payload(100, 'p');
  writer->InjectFaultForTesting({.write_errno = GetParam().error, .fail_past_bytes = 27 + 5});
  absl::Status status = writer->Append(payload);
  EXPECT_EQ(status.code(), GetParam().code);
  EXPECT_EQ(status.message(),
            absl::StrCat("session log ", path, ": append of a 108-byte record at byte 27: write: ", GetParam().text));
  EXPECT_EQ(writer->bytes(), 27);
  EXPECT_EQ(FileSize(path), 27);
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("abc", ""));
  EXPECT_EQ(log->tail_problem, "");

  writer->InjectFaultForTesting({});
  ASSERT_TRUE(writer->Append(payload).ok());
  EXPECT_EQ(writer->bytes(), 27 + 108);
  log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("abc", "", payload));
  EXPECT_EQ(log->tail_problem, "");
}

INSTANTIATE_TEST_SUITE_P(
    Errors, InjectedWriteFailureTest,
    ::testing::Values(InjectedWriteCase{ENOSPC, absl::StatusCode::kResourceExhausted, "No space left on device"},
                      InjectedWriteCase{EDQUOT, absl::StatusCode::kResourceExhausted, "Disk quota exceeded"},
                      InjectedWriteCase{EIO, absl::StatusCode::kInternal, "Input/output error"},
                      InjectedWriteCase{EFBIG, absl::StatusCode::kInternal, "File too large"}));

TEST_F(LogFileTest, AWriteFailingBeforeItsFirstByteLeavesTheLogAsItWas) {
  const std::string path = Path("s.log");
  std::unique_ptr<LogWriter> writer = MustCreate(path);
  ASSERT_TRUE(writer->Append("abc").ok());
  writer->InjectFaultForTesting({.write_errno = ENOSPC, .fail_past_bytes = 19});
  EXPECT_EQ(writer->Append("x").code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(ReadFile(path), std::string(kFileHeader) + kAbcFrame);
}

TEST_F(LogFileTest, AFailedSyncIsDataLossAndCutsTheRecordOff) {
  const std::string path = Path("s.log");
  std::unique_ptr<LogWriter> writer = MustCreate(path);
  ASSERT_TRUE(writer->Append("abc").ok());
  writer->InjectFaultForTesting({.sync_errno = EIO});
  absl::Status status = writer->Append("abc");
  EXPECT_EQ(status.code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(status.message(), absl::StrCat("session log ", path,
                                           ": append of a 11-byte record at byte 19: fdatasync: Input/output error "
                                           "(records appended since the last successful sync may not be on the "
                                           "device)"));
  EXPECT_EQ(writer->bytes(), 19);
  EXPECT_EQ(ReadFile(path), std::string(kFileHeader) + kAbcFrame);
  EXPECT_TRUE(writer->dirty());  // Sync must be tried again
  status = writer->Sync();
  EXPECT_EQ(status.code(), absl::StatusCode::kDataLoss);
  writer->InjectFaultForTesting({});
  ASSERT_TRUE(writer->Append("").ok());
  EXPECT_FALSE(writer->dirty());
  EXPECT_EQ(ReadFile(path), std::string(kFileHeader) + kAbcFrame + kEmptyFrame);
}

TEST_F(LogFileTest, ASyncOutOfSpaceIsResourceExhausted) {
  std::unique_ptr<LogWriter> writer = MustCreate(Path("s.log"), "none");
  ASSERT_TRUE(writer->Append("abc").ok());
  writer->InjectFaultForTesting({.sync_errno = ENOSPC});
  EXPECT_EQ(writer->Sync().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_TRUE(writer->dirty());
}

// If even the cut fails, the partial record stays past bytes() until the next Append cuts it
// (or fails without writing); it never ends up between two good records.
TEST_F(LogFileTest, AFailedCutIsRetriedBeforeTheNextRecordIsWritten) {
  const std::string path = Path("s.log");
  std::unique_ptr<LogWriter> writer = MustCreate(path);
  ASSERT_TRUE(writer->Append("abc").ok());
  writer->InjectFaultForTesting({.write_errno = ENOSPC, .fail_past_bytes = 19 + 5, .truncate_errno = EIO});
  absl::Status status = writer->Append("abc");
  EXPECT_EQ(status.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(status.message(), absl::StrCat("session log ", path,
                                           ": append of a 11-byte record at byte 19: write: No space left on device; "
                                           "cutting the partial record off failed too (ftruncate: Input/output "
                                           "error), the next append retries it"));
  EXPECT_EQ(FileSize(path), 19 + 5);  // the torn frame is still there...
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("abc"));  // ... and a reader stops before it
  EXPECT_EQ(log->tail_problem, "record 1 at byte 19: torn frame header: 5 of 8 bytes");

  writer->InjectFaultForTesting({.truncate_errno = EIO});
  status = writer->Append("");
  EXPECT_EQ(status.code(), absl::StatusCode::kInternal);
  EXPECT_EQ(status.message(), absl::StrCat("session log ", path,
                                           ": cutting a failed append's partial record off at byte 19 failed again "
                                           "(ftruncate: Input/output error)"));
  EXPECT_EQ(FileSize(path), 19 + 5);

  writer->InjectFaultForTesting({});
  ASSERT_TRUE(writer->Append("").ok());
  EXPECT_EQ(ReadFile(path), std::string(kFileHeader) + kAbcFrame + kEmptyFrame);
}

// --- ReadLog --------------------------------------------------------------------------------

TEST_F(LogFileTest, ReadLogRefusesAFileLargerThanTheLimit) {
  const std::string path = Path("s.log");
  WriteFile(path, std::string(kFileHeader) + kAbcFrame);
  absl::StatusOr<DecodedLog> log = ReadLog(path, 18);
  ASSERT_FALSE(log.ok());
  EXPECT_EQ(log.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(log.status().message(),
            absl::StrCat("session log ", path, ": 19 bytes, more than the limit of 18 bytes to read"));
  log = ReadLog(path, 19);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("abc"));
}

TEST_F(LogFileTest, ReadLogOfAMissingFileIsNotFound) {
  const std::string path = Path("gone.log");
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_FALSE(log.ok());
  EXPECT_EQ(log.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(log.status().message(), absl::StrCat("session log ", path, ": open: No such file or directory"));
}

TEST_F(LogFileTest, ReadLogNamesTheFileInDecodeErrors) {
  const std::string path = Path("s.log");
  WriteFile(path, std::string("HFLOG\0\0\7", 8));
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_FALSE(log.ok());
  EXPECT_EQ(log.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(log.status().message(), absl::StrCat("session log ", path,
                                                 ": session log format version 7 is not supported (this build "
                                                 "reads version 1)"));
}

TEST_F(LogFileTest, ReadLogOfAnEmptyFileIsAnEmptyLog) {
  const std::string path = Path("s.log");
  WriteFile(path, "");
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, IsEmpty());
  EXPECT_EQ(log->good_bytes, 0);
  EXPECT_EQ(log->tail_problem, "");
}

// --- a real full disk -----------------------------------------------------------------------

// A 64 KiB tmpfs (16 pages), mounted for the test: needs root (or CAP_SYS_ADMIN), else skipped.
class FullDiskTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/journal_full_disk_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    if (mount("tmpfs", dir_.c_str(), "tmpfs", 0, "size=64k") != 0) {
      GTEST_SKIP() << "cannot mount a tmpfs on " << dir_ << ": " << std::strerror(errno)
                   << " (the test needs root or CAP_SYS_ADMIN)";
    }
    mounted_ = true;
  }
  void TearDown() override {
    if (mounted_) {
      EXPECT_EQ(umount2(dir_.c_str(), 0), 0) << std::strerror(errno);
    }
    rmdir(dir_.c_str());
  }

  // Writes to `path` until the file system refuses; returns the bytes written.
  static int64_t Fill(const std::string& path) {
    const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    EXPECT_GE(fd, 0) << std::strerror(errno);
    const std::string chunk(4096, 'f');
    int64_t written = 0;
    for (;;) {
      const ssize_t n = write(fd, chunk.data(), chunk.size());
      if (n <= 0) {
        EXPECT_EQ(errno, ENOSPC);
        break;
      }
      written += n;
    }
    close(fd);
    return written;
  }

  std::string dir_;
  bool mounted_ = false;
};

TEST_F(FullDiskTest, AppendOnAFullDiskIsResourceExhaustedAndTheLogStaysWhole) {
  const std::string path = dir_ + "/s.log";
  absl::StatusOr<std::unique_ptr<LogWriter>> created = LogWriter::Create(path, FsyncPolicy());
  ASSERT_TRUE(created.ok()) << created.status();
  LogWriter& writer = **created;
  const std::vector<std::string> early = {std::string(1000, 'a'), std::string(1000, 'b'), std::string(1000, 'c')};
  for (const std::string& p : early) ASSERT_TRUE(writer.Append(p).ok());
  const int64_t before = writer.bytes();
  ASSERT_EQ(before, 8 + 3 * 1008);  // in the log's first page, which has 1064 bytes left

  const std::string filler = dir_ + "/filler";
  EXPECT_GT(Fill(filler), 0);
  // 10 008 bytes need pages the file system no longer has: at most the first page's rest is
  // written, then ENOSPC.
  const std::string big(10000, 'z');
  absl::Status status = writer.Append(big);
  EXPECT_EQ(status.code(), absl::StatusCode::kResourceExhausted) << status;
  EXPECT_THAT(status.message(), HasSubstr(absl::StrCat("session log ", path, ": append of a 10008-byte record at byte ",
                                                       before, ": write: No space left on device")));
  EXPECT_EQ(writer.bytes(), before);
  EXPECT_EQ(FileSize(path), before);
  absl::StatusOr<DecodedLog> log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_EQ(log->records, early);
  EXPECT_EQ(log->tail_problem, "");

  // A new log cannot be created either (its header needs a page); no empty file is left behind.
  absl::StatusOr<std::unique_ptr<LogWriter>> second = LogWriter::Create(dir_ + "/t.log", FsyncPolicy());
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(second.status().message(),
            absl::StrCat("session log ", dir_, "/t.log: write header: No space left on device"));
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/t.log"));

  ASSERT_EQ(unlink(filler.c_str()), 0);  // space returned
  ASSERT_TRUE(writer.Append(big).ok());
  EXPECT_EQ(writer.bytes(), before + 10008);
  log = ReadLog(path, kNoLimit);
  ASSERT_TRUE(log.ok()) << log.status();
  ASSERT_EQ(log->records.size(), 4u);
  EXPECT_EQ(log->records[3], big);
  EXPECT_EQ(log->tail_problem, "");
}

}  // namespace
}  // namespace hotfire::journal
