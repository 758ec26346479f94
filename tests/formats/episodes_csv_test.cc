#include "hotfire/formats/episodes_csv.h"

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::formats {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;

class EpisodesCsvFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/episodes_csv_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

void ExpectParseError(const std::string& text, const std::string& message) {
  absl::StatusOr<std::vector<AlarmEpisode>> episodes = ParseEpisodesCsv(text, "e.csv");
  ASSERT_FALSE(episodes.ok());
  EXPECT_EQ(episodes.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(episodes.status().message()), message);
}

TEST_F(EpisodesCsvFileTest, WritesAndReadsBackEpisodes) {
  const std::vector<AlarmEpisode> episodes = {
      {"ekf_p_out", FlagDirection::kS1, "p_out_below_model", 35'100'000'000, 36'000'000'000},
      {"rls_c", FlagDirection::kS2, "c_below_reference", 48'000'000'000, 48'000'000'000}};
  const std::string path = dir_ / "episodes.csv";
  ASSERT_TRUE(WriteEpisodesCsv(episodes, path).ok());
  EXPECT_EQ(*ReadTextFile(path),
            "detector,direction,flag,start_ns,end_ns\n"
            "ekf_p_out,s1,p_out_below_model,35100000000,36000000000\n"
            "rls_c,s2,c_below_reference,48000000000,48000000000\n");
  absl::StatusOr<std::vector<AlarmEpisode>> back = ReadEpisodesCsv(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, episodes);
}

TEST(EpisodesCsvTest, EmptyListIsJustTheHeader) {
  absl::StatusOr<std::vector<AlarmEpisode>> episodes =
      ParseEpisodesCsv("detector,direction,flag,start_ns,end_ns\r\n", "e.csv");
  ASSERT_TRUE(episodes.ok());
  EXPECT_TRUE(episodes->empty());
}

TEST(EpisodesCsvTest, ReportsEachErrorWithFileLineAndField) {
  const std::string header = "detector,direction,flag,start_ns,end_ns\n";
  ExpectParseError("",
                   "e.csv:1:1: empty file: expected the header 'detector,direction,flag,start_ns,end_ns'");
  ExpectParseError("detector,dir,flag,start_ns,end_ns\n",
                   "e.csv:1:2: expected column 'direction', got 'dir' (the header is "
                   "'detector,direction,flag,start_ns,end_ns')");
  ExpectParseError(header + "d,s1,f,1,2,3\n", "e.csv:2:6: expected 5 fields as in the header, got 6");
  ExpectParseError(header + ",s1,f,1,2\n", "e.csv:2:1: empty detector name");
  ExpectParseError(header + "d,up,f,1,2\n", "e.csv:2:2: direction 'up' is not s1 or s2");
  ExpectParseError(header + "d,s1,,1,2\n", "e.csv:2:3: empty flag name");
  ExpectParseError(header + "d,s1,f,x,2\n", "e.csv:2:4: start_ns 'x' is not an integer number of nanoseconds");
  ExpectParseError(header + "d,s1,f,1,2e3\n",
                   "e.csv:2:5: end_ns '2e3' is not an integer number of nanoseconds");
  ExpectParseError(header + "d,s1,f,1,2\nd,s2,f,9,3\n", "e.csv:3:5: end_ns 3 is before start_ns 9");
}

TEST_F(EpisodesCsvFileTest, RefusesEpisodesThatWouldNotReadBack) {
  const std::string path = dir_ / "episodes.csv";
  absl::Status status = WriteEpisodesCsv({{"", FlagDirection::kS1, "f", 0, 1}}, path);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(status.message()),
            "episodes[0].detector: '' cannot be a CSV cell (empty, or holds ',', ';', a line break "
            "or edge spaces)");
  status = WriteEpisodesCsv({{"d", FlagDirection::kS1, "f\n", 0, 1}}, path);
  EXPECT_THAT(std::string(status.message()), ::testing::StartsWith("episodes[0].flag_name: "));
  status = WriteEpisodesCsv({{"d", FlagDirection::kS2, "f", 2, 1}}, path);
  EXPECT_EQ(std::string(status.message()), "episodes[0]: end_ns 1 is before start_ns 2");
  status = WriteEpisodesCsv({{"d", static_cast<FlagDirection>(7), "f", 0, 1}}, path);
  EXPECT_EQ(std::string(status.message()), "episodes[0].direction: unknown value 7");
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(EpisodesCsvFileTest, WriteIntoMissingDirectoryLeavesNothing) {
  absl::Status status = WriteEpisodesCsv({}, (dir_ / "missing" / "e.csv").string());
  EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(fs::is_empty(dir_));
}

}  // namespace
}  // namespace hotfire::formats
