#include "hotfire/formats/recording_csv.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::formats {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// A fresh directory per test, removed afterwards.
class RecordingCsvFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/recording_csv_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::vector<std::string> DirEntries() const {
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(dir_)) names.push_back(entry.path().filename());
    std::sort(names.begin(), names.end());
    return names;
  }
  fs::path dir_;
};

std::string Message(const absl::Status& status) { return std::string(status.message()); }

void ExpectParseError(const std::string& text, const std::string& message) {
  absl::StatusOr<Recording> recording = ParseRecordingCsv(text, "t.csv");
  ASSERT_FALSE(recording.ok());
  EXPECT_EQ(recording.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Message(recording.status()), message);
}

// Same bits, or both NaN (a NaN's payload and sign are not kept: every NaN is written "nan").
void ExpectSameDouble(double expected, double actual) {
  if (std::isnan(expected)) {
    EXPECT_TRUE(std::isnan(actual));
  } else {
    EXPECT_EQ(std::bit_cast<uint64_t>(expected), std::bit_cast<uint64_t>(actual))
        << "expected " << expected << " got " << actual;
  }
}

TEST_F(RecordingCsvFileTest, WritesShortestRoundTripText) {
  Recording recording;
  recording.channel_names = {"p_in", "q"};
  recording.time_ns = {0, 1000, 2000};
  recording.columns = {{0.1, 1e-300, kNaN}, {-0.0, 6000000.123456789, -kInf}};
  const std::string path = dir_ / "run.csv";
  ASSERT_TRUE(WriteRecordingCsv(recording, path).ok());
  absl::StatusOr<std::string> text = ReadTextFile(path);
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(*text,
            "time_ns,p_in,q\n"
            "0,0.1,-0\n"
            "1000,1e-300,6000000.123456789\n"
            "2000,nan,-inf\n");
  EXPECT_THAT(DirEntries(), ElementsAre("run.csv"));  // no temporary left behind
}

TEST_F(RecordingCsvFileTest, ReadsBackWhatItWritesBitForBit) {
  Recording recording;
  recording.channel_names = {"a"};
  const std::vector<double> values = {0.1,
                                      1e-300,
                                      -0.0,
                                      0.0,
                                      6000000.123456789,
                                      kNaN,
                                      kInf,
                                      -kInf,
                                      std::numeric_limits<double>::denorm_min(),
                                      std::numeric_limits<double>::max(),
                                      std::numeric_limits<double>::lowest(),
                                      1.0 / 3.0,
                                      -2.2250738585072014e-308};
  for (size_t i = 0; i < values.size(); ++i) recording.time_ns.push_back(static_cast<int64_t>(i) - 3);
  recording.columns = {values};
  const std::string path = dir_ / "values.csv";
  ASSERT_TRUE(WriteRecordingCsv(recording, path).ok());
  absl::StatusOr<Recording> back = ReadRecordingCsv(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->channel_names, recording.channel_names);
  EXPECT_EQ(back->time_ns, recording.time_ns);
  ASSERT_EQ(back->columns.size(), 1u);
  ASSERT_EQ(back->columns[0].size(), values.size());
  for (size_t i = 0; i < values.size(); ++i) ExpectSameDouble(values[i], back->columns[0][i]);
}

class RecordingCsvRandomTest : public RecordingCsvFileTest,
                               public ::testing::WithParamInterface<uint64_t> {};

TEST_P(RecordingCsvRandomTest, RandomBitPatternsRoundTrip) {
  std::mt19937_64 rng(GetParam());
  Recording recording;
  recording.channel_names = {"x", "y", "z"};
  recording.columns.resize(3);
  int64_t t = -1'000'000'000;
  for (int i = 0; i < 500; ++i) {
    t += 1 + static_cast<int64_t>(rng() % 1'000'000'000);
    recording.time_ns.push_back(t);
    recording.columns[0].push_back(std::bit_cast<double>(rng()));  // any double, NaNs included
    recording.columns[1].push_back(std::ldexp(static_cast<double>(rng() >> 11), -53) * 1e5);
    recording.columns[2].push_back(-std::ldexp(static_cast<double>(rng() >> 11), -80));
  }
  const std::string path = dir_ / "random.csv";
  ASSERT_TRUE(WriteRecordingCsv(recording, path).ok());
  absl::StatusOr<Recording> back = ReadRecordingCsv(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->time_ns, recording.time_ns);
  for (size_t c = 0; c < 3; ++c) {
    for (size_t i = 0; i < recording.time_ns.size(); ++i) {
      ExpectSameDouble(recording.columns[c][i], back->columns[c][i]);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, RecordingCsvRandomTest, ::testing::Values(1u, 2u, 3u, 42u, 2024u));

TEST(RecordingCsvTest, EmptyFileIsAnError) {
  ExpectParseError("", "t.csv:1:1: empty file: expected a header line");
  ExpectParseError("\r\n\n", "t.csv:1:1: empty file: expected a header line");
}

TEST(RecordingCsvTest, HeaderWithoutTimeColumnFirstIsAnError) {
  ExpectParseError("p_in,time_ns\n1,2\n",
                   "t.csv:1:1: first column must be time_ns, time_s or datetime, got 'p_in'");
}

TEST(RecordingCsvTest, EmptyColumnNameIsAnError) {
  ExpectParseError("time_ns,a,,b\n", "t.csv:1:3: empty column name");
}

TEST(RecordingCsvTest, DuplicateColumnNameIsAnError) {
  ExpectParseError("time_ns,a,b,a\n", "t.csv:1:4: duplicate column name 'a' (also column 2)");
}

TEST(RecordingCsvTest, CellThatIsNotANumberIsAnError) {
  ExpectParseError("time_ns,a,b\n0,1,2\n1,3,x1\n", "t.csv:3:3: 'x1' is not a number");
  ExpectParseError("time_ns,a\n0,1.5.2\n", "t.csv:2:2: '1.5.2' is not a number");
  ExpectParseError("time_ns,a\n0,+1\n", "t.csv:2:2: '+1' is not a number");
  ExpectParseError("time_ns,a\n0,1e999\n", "t.csv:2:2: '1e999' is not a number");
}

TEST(RecordingCsvTest, RaggedLineIsAnError) {
  ExpectParseError("time_ns,a\n0,1\n1,2,3\n", "t.csv:3:3: expected 2 fields as in the header, got 3");
  ExpectParseError("time_ns,a,b\n0,1\n", "t.csv:2:3: expected 3 fields as in the header, got 2");
}

TEST(RecordingCsvTest, TimeGoingBackwardsIsAnError) {
  ExpectParseError("time_ns,a\n5,1\n3,1\n",
                   "t.csv:3:1: time '3' (3 ns) is not after the previous sample's (5 ns, line 2)");
}

TEST(RecordingCsvTest, RepeatedTimeIsAnErrorAndLineNumbersCountSkippedEmptyLines) {
  ExpectParseError("time_ns,a\n5,1\n\n5,1\n",
                   "t.csv:4:1: time '5' (5 ns) is not after the previous sample's (5 ns, line 2)");
}

TEST(RecordingCsvTest, BadTimeCellIsAnError) {
  ExpectParseError("time_ns,a\n1.5,1\n", "t.csv:2:1: '1.5' is not an integer number of nanoseconds");
  ExpectParseError("time_s,a\nabc,1\n", "t.csv:2:1: 'abc' is not a number of seconds");
  ExpectParseError("datetime;a\n2020-02-30 00:00:00;1\n",
                   "t.csv:2:1: '2020-02-30 00:00:00' is not a date and time "
                   "\"YYYY-MM-DD HH:MM:SS[.fraction][Z|+HH:MM]\"");
  ExpectParseError("datetime;a\n2020-03-09 24:00:00;1\n",
                   "t.csv:2:1: '2020-03-09 24:00:00' is not a date and time "
                   "\"YYYY-MM-DD HH:MM:SS[.fraction][Z|+HH:MM]\"");
}

TEST(RecordingCsvTest, AcceptsMixedCrlfAndLfAndNoFinalNewline) {
  absl::StatusOr<Recording> r = ParseRecordingCsv("time_ns,a,b\r\n0,1,2\n10,3,4\r\n20,5,6", "t.csv");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_THAT(r->channel_names, ElementsAre("a", "b"));
  EXPECT_THAT(r->time_ns, ElementsAre(0, 10, 20));
  EXPECT_THAT(r->columns[0], ElementsAre(1.0, 3.0, 5.0));
  EXPECT_THAT(r->columns[1], ElementsAre(2.0, 4.0, 6.0));
}

TEST(RecordingCsvTest, EmptyCellsAndNanAreNaN) {
  absl::StatusOr<Recording> r = ParseRecordingCsv("time_ns,a,b\n0,,nan\n1, NaN ,-inf\n", "t.csv");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(std::isnan(r->columns[0][0]));
  EXPECT_TRUE(std::isnan(r->columns[1][0]));
  EXPECT_TRUE(std::isnan(r->columns[0][1]));
  EXPECT_EQ(r->columns[1][1], -kInf);
}

TEST(RecordingCsvTest, ReadsSkabStyleSemicolonsAndDatetime) {
  // The SKAB layout: ';', a datetime first column, CRLF and LF mixed, spaces in a column name.
  const std::string text =
      "datetime;Accelerometer1RMS;Pressure;Volume Flow RateRMS;anomaly;changepoint\r\n"
      "2020-03-09 10:14:33;0.0265878;0.054711;32.0;0.0;0.0\r\n"
      "2020-03-09 10:14:34;0.0261697;0.382638;32.0;0.0;0.0\n"
      "2020-03-09 10:17:01;0.026199;0.710565;31.5;1.0;1.0\r\n";
  absl::StatusOr<Recording> r = ParseRecordingCsv(text, "skab.csv");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_THAT(r->channel_names, ElementsAre("Accelerometer1RMS", "Pressure", "Volume Flow RateRMS",
                                            "anomaly", "changepoint"));
  // 2020-03-09 by hand: 1970..2019 is 50 years with 12 leap days (1972..2016), 18262 days;
  // then January (31) + February 2020 (29) + 8 days = 68, so day 18330 since the epoch.
  // 18330 * 86400 + 10 h 14 min 33 s (36873 s) = 1583748873 s.
  constexpr int64_t kFirst = 1583748873LL * 1'000'000'000;
  EXPECT_THAT(r->time_ns, ElementsAre(kFirst, kFirst + 1'000'000'000, kFirst + 148'000'000'000));
  EXPECT_EQ(r->columns[1][1], 0.382638);
  EXPECT_EQ(r->columns[2][2], 31.5);
  EXPECT_EQ(r->columns[4][2], 1.0);
}

TEST(RecordingCsvTest, DatetimeAcceptsFractionTSeparatorAndZ) {
  absl::StatusOr<Recording> r = ParseRecordingCsv(
      "datetime,a\n1969-12-31 23:59:59,4\n1970-01-01 00:00:00,1\n1970-01-01T00:00:00.25Z,2\n"
      "1970-01-02 00:00:00.000000001,3\n",
      "t.csv");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_THAT(r->time_ns, ElementsAre(-1'000'000'000, 0, 250'000'000, 86'400'000'000'001));
}

TEST(RecordingCsvTest, TimeInSecondsConvertsDecimalsExactly) {
  absl::StatusOr<Recording> r =
      ParseRecordingCsv("time_s,a\n-0.5,0\n0.001,0\n12.345678901,0\n13,0\n1.3e1 ,0\n", "t.csv");
  ASSERT_FALSE(r.ok());  // 1.3e1 s == 13 s repeats the time
  EXPECT_EQ(Message(r.status()),
            "t.csv:6:1: time '1.3e1' (13000000000 ns) is not after the previous sample's "
            "(13000000000 ns, line 5)");
  r = ParseRecordingCsv("time_s,a\n-0.5,0\n0.001,0\n12.345678901,0\n13,0\n1.5e1,0\n", "t.csv");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_THAT(r->time_ns,
              ElementsAre(-500'000'000, 1'000'000, 12'345'678'901, 13'000'000'000, 15'000'000'000));
}

TEST(RecordingCsvTest, ReadsTheSkabValveFileWhenPresent) {
  const std::string path = std::string(HOTFIRE_SOURCE_DIR) + "/../shared/data/skab/valve1/0.csv";
  if (!fs::exists(path)) GTEST_SKIP() << path << " is absent";
  absl::StatusOr<Recording> r = ReadRecordingCsv(path);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->channel_names.size(), 10u);
  EXPECT_EQ(r->channel_names[0], "Accelerometer1RMS");
  EXPECT_EQ(r->channel_names[7], "Volume Flow RateRMS");
  ASSERT_GT(r->size(), 1000);
  EXPECT_EQ(r->time_ns[0], 1583748873LL * 1'000'000'000);  // 2020-03-09 10:14:33, as above
  EXPECT_EQ(r->columns[0][0], 0.0265878);
}

TEST_F(RecordingCsvFileTest, MissingFileIsNotFoundNamingThePath) {
  const std::string path = dir_ / "absent.csv";
  absl::StatusOr<Recording> r = ReadRecordingCsv(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(Message(r.status()), ::testing::HasSubstr(path));
}

TEST_F(RecordingCsvFileTest, ErrorsNameTheFileRead) {
  const std::string path = dir_ / "bad.csv";
  ASSERT_TRUE(WriteTextFileAtomically(path, "time_ns,a\n0,zz\n").ok());
  absl::StatusOr<Recording> r = ReadRecordingCsv(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(Message(r.status()), path + ":2:2: 'zz' is not a number");
}

TEST_F(RecordingCsvFileTest, WriteIntoMissingDirectoryFailsAndLeavesNothing) {
  Recording recording;
  recording.channel_names = {"a"};
  recording.time_ns = {0};
  recording.columns = {{1.0}};
  const absl::Status status = WriteRecordingCsv(recording, (dir_ / "no_such_dir" / "run.csv").string());
  EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(DirEntries().empty());
}

TEST_F(RecordingCsvFileTest, FailedRenameRemovesTheTemporaryFile) {
  // The target is a directory: the temporary file is written, then rename() fails.
  fs::create_directory(dir_ / "run.csv");
  Recording recording;
  recording.channel_names = {"a"};
  recording.time_ns = {0};
  recording.columns = {{1.0}};
  const absl::Status status = WriteRecordingCsv(recording, (dir_ / "run.csv").string());
  EXPECT_FALSE(status.ok());
  EXPECT_THAT(Message(status), ::testing::HasSubstr("cannot rename"));
  EXPECT_THAT(DirEntries(), ElementsAre("run.csv"));
  EXPECT_TRUE(fs::is_directory(dir_ / "run.csv"));
}

struct BadRecordingCase {
  std::string name;
  Recording recording;
  std::string message;
};

class BadRecordingTest : public RecordingCsvFileTest,
                         public ::testing::WithParamInterface<BadRecordingCase> {};

TEST_P(BadRecordingTest, IsRefusedAndKeepsThePreviousFile) {
  const std::string path = dir_ / "run.csv";
  ASSERT_TRUE(WriteTextFileAtomically(path, "previous").ok());
  const absl::Status status = WriteRecordingCsv(GetParam().recording, path);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Message(status), GetParam().message);
  EXPECT_EQ(*ReadTextFile(path), "previous");
  EXPECT_THAT(DirEntries(), ElementsAre("run.csv"));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadRecordingTest,
    ::testing::Values(
        BadRecordingCase{"ShortColumn", Recording{{"a", "b"}, {0, 1}, {{1, 2}, {3}}},
                         "recording: columns[1] ('b') has 1 values, time_ns has 2"},
        BadRecordingCase{"MissingColumn", Recording{{"a", "b"}, {0}, {{1}}},
                         "recording: 2 channel names but 1 columns"},
        BadRecordingCase{"CommaInName", Recording{{"a,b"}, {0}, {{1}}},
                         "recording: channel_names[0]: 'a,b' cannot be a CSV column name (empty, "
                         "or holds ',', ';', a line break or edge spaces)"},
        BadRecordingCase{"DuplicateName", Recording{{"a", "a"}, {0}, {{1}, {2}}},
                         "recording: channel_names[1]: duplicate name 'a'"},
        BadRecordingCase{"NameIsTimeColumn", Recording{{"time_ns"}, {0}, {{1}}},
                         "recording: channel_names[0]: duplicate name 'time_ns'"},
        BadRecordingCase{"TimeRepeats", Recording{{"a"}, {0, 7, 7}, {{1, 2, 3}}},
                         "recording: time_ns[2] = 7 is not after time_ns[1] = 7"}),
    [](const ::testing::TestParamInfo<BadRecordingCase>& info) { return info.param.name; });

}  // namespace
}  // namespace hotfire::formats
