#include "hotfire/formats/recording_reader.h"

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::formats {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

class RecordingReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/recording_reader_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = dir_ / name;
    EXPECT_TRUE(WriteTextFileAtomically(path, text).ok());
    return path;
  }
  fs::path dir_;
};

// 20000 rows, ~300 KB: several 64 KiB chunks, lines split across them. Row i: time 10*i, a = i,
// b = -i/4 (exact in binary).
std::string ManyRows() {
  std::string text = "time_ns,a,b\n";
  for (int i = 0; i < 20000; ++i) text += std::to_string(10 * i) + "," + std::to_string(i) + "," + std::to_string(-i) + "e0\n";
  return text;
}

TEST_F(RecordingReaderTest, ReadsAFileInBlocksOfAtMostTheRowsAskedFor) {
  const std::string path = Write("run.csv", ManyRows());
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenRecording(path);
  ASSERT_TRUE(reader.ok()) << reader.status();
  EXPECT_THAT((*reader)->channel_names(), ElementsAre("a", "b"));
  EXPECT_EQ((*reader)->source_name(), path);
  SampleBlock block;
  int64_t next = 0;
  while (true) {
    absl::StatusOr<int64_t> rows = (*reader)->Read(3001, &block);
    ASSERT_TRUE(rows.ok()) << rows.status();
    if (*rows == 0) break;
    EXPECT_LE(*rows, 3001);
    ASSERT_EQ(block.size(), *rows);
    ASSERT_EQ(block.columns.size(), 2u);
    for (int64_t k = 0; k < *rows; ++k, ++next) {
      ASSERT_EQ(block.time_ns[k], 10 * next);
      ASSERT_EQ(block.columns[0][k], static_cast<double>(next));
      ASSERT_EQ(block.columns[1][k], -static_cast<double>(next));
    }
  }
  EXPECT_EQ(next, 20000);
  EXPECT_EQ(*(*reader)->Read(10, &block), 0);  // stays at the end
}

TEST_F(RecordingReaderTest, ReadWholeRecordingRefusesMoreThanItsBound) {
  const std::string path = Write("run.csv", ManyRows());
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenRecording(path);
  ASSERT_TRUE(reader.ok());
  absl::StatusOr<Recording> whole = ReadWholeRecording(**reader, 19999);
  ASSERT_FALSE(whole.ok());
  EXPECT_EQ(whole.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(whole.status().message(), HasSubstr(path + ": more than 19999 samples"));
  reader = OpenRecording(path);
  whole = ReadWholeRecording(**reader, 20000);
  ASSERT_TRUE(whole.ok()) << whole.status();
  EXPECT_EQ(whole->size(), 20000);
  EXPECT_EQ(whole->time_ns.back(), 199990);
}

TEST_F(RecordingReaderTest, AnErrorIsReturnedAgainByEveryLaterRead) {
  const std::string path = Write("bad.csv", "time_ns,a\n0,1\n1,x\n");
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenRecording(path);
  ASSERT_TRUE(reader.ok());
  SampleBlock block;
  absl::StatusOr<int64_t> rows = (*reader)->Read(100, &block);  // the row before the bad line first
  ASSERT_TRUE(rows.ok()) << rows.status();
  EXPECT_THAT(block.time_ns, ElementsAre(0));
  rows = (*reader)->Read(100, &block);
  ASSERT_FALSE(rows.ok());
  EXPECT_EQ(rows.status().message(), path + ":3:2: 'x' is not a number");
  EXPECT_EQ((*reader)->Read(100, &block).status(), rows.status());
}

TEST_F(RecordingReaderTest, HeaderOnlyFailsAtTheFirstRead) {
  const std::string path = Write("empty.csv", "time_ns,a\n");
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenRecording(path);
  ASSERT_TRUE(reader.ok());
  SampleBlock block;
  EXPECT_EQ((*reader)->Read(100, &block).status().message(),
            path + ": no samples: the recording has a header (line 1) but no data line");
  EXPECT_EQ(OpenRecording(Write("nothing.csv", "")).status().message(),
            (dir_ / "nothing.csv").string() + ":1:1: empty file: expected a header line");
}

TEST_F(RecordingReaderTest, MissingFileIsNotFoundNamingIt) {
  const std::string path = dir_ / "absent.csv";
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenRecording(path);
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(reader.status().message(), HasSubstr(path));
}

TEST_F(RecordingReaderTest, TheWarningOfAnAssumedZoneComesOnce) {
  const std::string path = Write("naive.csv", "datetime,a\n2024-01-15 10:00:00,1\n2024-01-15 10:00:01,2\n");
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenRecording(path);
  ASSERT_TRUE(reader.ok());
  SampleBlock block;
  ASSERT_EQ(*(*reader)->Read(1, &block), 1);
  ASSERT_EQ(*(*reader)->Read(1, &block), 1);
  EXPECT_EQ((*reader)->TakeWarnings().size(), 1u);
  EXPECT_TRUE((*reader)->TakeWarnings().empty());
}

TEST_F(RecordingReaderTest, AWideFileGetsFewerRowsABlockSoABlockStaysBounded) {
  // 4096 channels: a block holds at most 2^20 values, so 256 rows, whatever was asked.
  std::string text = "time_ns";
  for (int c = 0; c < 4096; ++c) text += ",c" + std::to_string(c);
  text += "\n";
  for (int i = 0; i < 300; ++i) text += std::to_string(i) + std::string(4096, ',') + "\n";
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenRecording(Write("wide.csv", text));
  ASSERT_TRUE(reader.ok()) << reader.status();
  SampleBlock block;
  EXPECT_EQ(*(*reader)->Read(100000, &block), 256);
  EXPECT_EQ(*(*reader)->Read(100000, &block), 44);
  EXPECT_EQ(block.time_ns.front(), 256);
}

}  // namespace
}  // namespace hotfire::formats
