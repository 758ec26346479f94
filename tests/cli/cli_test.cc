// End-to-end tests of the `hotfire` program: real processes, real files.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/command_result.h"
#include "support/scratch_dir_test.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kCli = HOTFIRE_CLI_PATH;
const std::string kSource = HOTFIRE_SOURCE_DIR;

using Result = hotfire::testing::CommandResult;

using hotfire::testing::ReadFile;

class CliTest : public hotfire::testing::ScratchDirTest {
 protected:
  CliTest() : ScratchDirTest("hotfire_cli_") {}

  Result Run(const std::string& args) const { return Shell(kCli + " " + args); }

};

const std::string kReferenceRecording = kSource + "/tests/data/reference_run/recording.csv";
const std::string kReferenceLabels = kSource + "/tests/data/reference_run/labels.csv";
const std::string kReferenceConfig = kSource + "/configs/reference_run.json";

TEST_F(CliTest, DetectOnTheReferenceRunWritesTheSameBytesTwice) {
  ASSERT_TRUE(fs::exists(kReferenceRecording));
  for (const char* run : {"a", "b"}) {
    const Result r = Run("detect --quiet --recording " + kReferenceRecording + " --config " + kReferenceConfig +
                         " --out_dir " + (dir_ / run).string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const std::string a = ReadFile(dir_ / "a" / "outputs.csv");
  EXPECT_GT(a.size(), 1'000'000u);  // 60 000 rows of outputs
  EXPECT_EQ(a, ReadFile(dir_ / "b" / "outputs.csv"));
  EXPECT_EQ(ReadFile(dir_ / "a" / "episodes.csv"), ReadFile(dir_ / "b" / "episodes.csv"));
}

TEST_F(CliTest, DetectNamesTheFileLineAndColumnOfABadCellAndWritesNothing) {
  std::ofstream(dir_ / "bad.csv") << "time_ns,p_in,p_out,q,t_in,t_out\n"
                                  << "0,6000000,5000000,3.5,290,291\n"
                                  << "1000000,6000000,abc,3.5,290,291\n";
  fs::create_directories(dir_ / "out");
  const Result r = Run("detect --quiet --recording " + (dir_ / "bad.csv").string() + " --config " +
                       kReferenceConfig + " --out_dir " + (dir_ / "out").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("bad.csv:3:3"));
  EXPECT_THAT(r.err, HasSubstr("abc"));
  EXPECT_TRUE(fs::is_empty(dir_ / "out"));
}

TEST_F(CliTest, DetectNamesAMissingChannel) {
  std::ofstream(dir_ / "short.csv") << "time_ns,p_in,q\n0,6000000,3.5\n";
  fs::create_directories(dir_ / "out");
  const Result r = Run("detect --quiet --recording " + (dir_ / "short.csv").string() + " --config " +
                       kReferenceConfig + " --out_dir " + (dir_ / "out").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("no column 'p_out'"));
  EXPECT_TRUE(fs::is_empty(dir_ / "out"));
}

TEST_F(CliTest, DetectWarnsOfARecordingInPascalsDeclaredInBarAndStillRuns) {
  // The reference configuration with p_in declared in bar; the recording's p_in is in Pa (~1e5).
  std::string config = ReadFile(kReferenceConfig);
  const std::string declared = R"({"name": "p_in", "unit": "Pa")";
  ASSERT_NE(config.find(declared), std::string::npos);
  config.replace(config.find(declared), declared.size(), R"({"name": "p_in", "unit": "bar")");
  std::ofstream(dir_ / "bar.json") << config;
  std::ifstream reference(kReferenceRecording);
  std::ofstream recording(dir_ / "recording.csv");
  std::string line;
  for (int i = 0; i < 300 && std::getline(reference, line); ++i) recording << line << "\n";
  recording.close();
  const Result r = Run("detect --quiet --recording " + (dir_ / "recording.csv").string() + " --config " +
                       (dir_ / "bar.json").string() + " --out_dir " + dir_.string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("warning: " + (dir_ / "recording.csv").string() + ": channel p_in declared in bar has median 1"));
  EXPECT_THAT(r.err, HasSubstr("outside the plausible pressure range 100 to 1e+08 Pa (0.001 to 1000 bar): is it in Pa?"));
  EXPECT_THAT(r.err, Not(HasSubstr("channel p_out")));  // declared in Pa, as recorded
  EXPECT_TRUE(fs::exists(dir_ / "episodes.csv"));
}

TEST_F(CliTest, SimulateIsDeterministicForASeed) {
  for (const char* run : {"a", "b"}) {
    const Result r = Run(std::string("simulate --quiet --seed 7 --duration_s 5 --out_dir ") + (dir_ / run).string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  EXPECT_EQ(ReadFile(dir_ / "a" / "recording.csv"), ReadFile(dir_ / "b" / "recording.csv"));
  EXPECT_EQ(ReadFile(dir_ / "a" / "labels.csv"), ReadFile(dir_ / "b" / "labels.csv"));
}

TEST_F(CliTest, TheCommittedReferenceRunIsWhatSimulateMakesByDefault) {
  const Result r = Run("simulate --quiet --out_dir " + dir_.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(ReadFile(dir_ / "recording.csv"), ReadFile(kReferenceRecording));
  EXPECT_EQ(ReadFile(dir_ / "labels.csv"), ReadFile(kReferenceLabels));
}

TEST_F(CliTest, EvaluateScoresTheReferenceRun) {
  ASSERT_EQ(Run("detect --quiet --recording " + kReferenceRecording + " --config " + kReferenceConfig +
                " --outputs none --episodes " + (dir_ / "episodes.csv").string())
                .exit_code,
            0);
  const Result r = Run("evaluate --recording " + kReferenceRecording + " --labels " + kReferenceLabels +
                       " --episodes " + (dir_ / "episodes.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("leak"));
}

TEST_F(CliTest, EvaluateWithTheConfigScoresSilentDetectorsToo) {
  // An episodes file in which only one detector of the configuration raised anything.
  std::ofstream(dir_ / "episodes.csv") << "detector,direction,flag,start_ns,end_ns\n"
                                       << "rls_c,s2,flow_coefficient_low,38000000000,39000000000\n";
  const Result r = Run("evaluate --recording " + kReferenceRecording + " --labels " + kReferenceLabels +
                       " --episodes " + (dir_ / "episodes.csv").string() + " --config " + kReferenceConfig);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("detector rls_c"));
  EXPECT_THAT(r.out, HasSubstr("detector ekf_p_out"));  // silent: scored as having missed the leak
  EXPECT_THAT(r.out, HasSubstr("detector p_out_redline"));
}

TEST_F(CliTest, HelpListsTheCommandsOwnFlags) {
  const Result r = Run("detect --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.out, HasSubstr("--outputs"));
  EXPECT_THAT(r.out, HasSubstr("--recording"));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("--duration_s")));  // another command's flag
}

TEST_F(CliTest, UnknownCommandIsAUsageError) {
  const Result r = Run("frobnicate");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown command 'frobnicate'"));
}

}  // namespace
