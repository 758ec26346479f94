// End-to-end tests of `hotfire evaluate --runs / --runs_dir`: the real program on tiny runs
// written here, pooled figures checked against counts worked by hand.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/command_result.h"
#include "support/scratch_dir_test.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kCli = HOTFIRE_CLI_PATH;
constexpr long long kS = 1'000'000'000;

using Result = hotfire::testing::CommandResult;

using hotfire::testing::ReadFile;

// A recording sampled at 1 Hz, 0 to n - 1 s (the channel's values do not matter to evaluate).
void WriteRecording(const fs::path& path, int n) {
  std::ofstream out(path);
  out << "time_ns,p\n";
  for (int i = 0; i < n; ++i) out << i * kS << ",1\n";
}

std::string Sec(long long s) { return std::to_string(s * kS); }

// One CSV row per detector, keyed by header name: the pooled output.
std::map<std::string, std::map<std::string, std::string>> ParseCsv(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  for (std::stringstream h(line); std::getline(h, line, ',');) header.push_back(line);
  std::map<std::string, std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::stringstream cells(line);
    std::map<std::string, std::string> row;
    std::string cell;
    for (size_t i = 0; std::getline(cells, cell, ','); ++i) row[i < header.size() ? header[i] : "?"] = cell;
    rows[row["detector"]] = row;
  }
  return rows;
}

double Num(const std::map<std::string, std::string>& row, const std::string& key) {
  const auto it = row.find(key);
  EXPECT_NE(it, row.end()) << key;
  return it == row.end() ? -1e300 : std::stod(it->second);
}

class EvaluateManyTest : public hotfire::testing::ScratchDirTest {
 protected:
  EvaluateManyTest() : ScratchDirTest("hotfire_eval_many_") {}

  Result Run(const std::string& args) const { return Shell(kCli + " evaluate " + args); }

  // Two runs, in folders runs/a and runs/b (what simulate --out_dir and detect --out_dir write).
  //  a: 100 s; fault 20-40 s; nuisance (noise burst) 60-62 s.
  //     x: episodes 22-39 s (detects, delay 2 s) and 61 s (a false alarm in the burst).
  //     y: episodes 20 s and 40 s: sees only the fault's edges.
  //  b: 50 s; fault 10-14 s. x: episode 30 s (false alarm). y: no episode (silent).
  void WriteTwoRuns() {
    const fs::path a = dir_ / "runs" / "a", b = dir_ / "runs" / "b";
    fs::create_directories(a);
    fs::create_directories(b);
    WriteRecording(a / "recording.csv", 100);
    std::ofstream(a / "labels.csv") << "start_ns,end_ns,kind,name\n"
                                    << Sec(20) << "," << Sec(40) << ",fault,leak\n"
                                    << Sec(60) << "," << Sec(62) << ",nuisance,noise burst\n";
    std::ofstream(a / "episodes.csv") << "detector,direction,flag,start_ns,end_ns\n"
                                      << "x,s1,p_high," << Sec(22) << "," << Sec(39) << "\n"
                                      << "x,s1,p_high," << Sec(61) << "," << Sec(61) << "\n"
                                      << "y,s1,p_high," << Sec(20) << "," << Sec(20) << "\n"
                                      << "y,s2,p_low," << Sec(40) << "," << Sec(40) << "\n";
    WriteRecording(b / "recording.csv", 50);
    std::ofstream(b / "labels.csv") << "start_ns,end_ns,kind,name\n" << Sec(10) << "," << Sec(14) << ",fault,leak\n";
    std::ofstream(b / "episodes.csv") << "detector,direction,flag,start_ns,end_ns\n"
                                      << "x,s1,p_high," << Sec(30) << "," << Sec(30) << "\n";
  }

};

// Hand counts (grace 0, NAB window 10 s, Standard profile; A(0.2) = 0.890421266296, the SKAB
// curve at 0.2 of a window, see tests/eval/episode_scorer_test.cc):
//  x: faults 2, detected 1 (a, 2 s). False alarms 2 (61 s in a's burst, 30 s in b), 1 nuisance.
//     Fault-free time: a 99 s - [20, 40] = 79 s, b 49 s - [10, 14] = 45 s: 124 s, so
//     2 / 124 s = 58.0645 per hour; nuisance time 2 s.
//     Point-wise: a TP 18 (22-39) FN 3 (20, 21, 40) FP 1 (61) TN 78; b TP 0 FN 5 FP 1 TN 44:
//     TP 18 FP 2 TN 122 FN 8, F1 = 36 / 46.
//     NAB windows: a [20, 30] [40, 50]; b [10, 20] and (20, 24]. Starts: a 22 (A(0.2)), FN, FP 61;
//     b FN, FN, FP 30: raw A - 3.22, null -4, perfect 4: 100 (A + 0.78) / 8 = 20.8803.
//     Edges: a 22 (A(0.2)), 40 (p = 0: 1), FP 61 and 62; b FN, FN, FP 30 and 31: raw A - 1.44:
//     100 (A + 2.56) / 8 = 43.1303.
//  y: faults 2, detected 1 (a, 0 s), no false alarm. Point-wise: a TP 2 FN 19 TN 79; b FN 5
//     TN 45: F1 = 4 / 28 = 0.1429, beside the same detection rate as x. NAB: a 2 windows hit at
//     p = 0 (starts 20, 40; edges 20, 40, with 21 and 41 ignored), b 2 misses: 100 (2 - 2 + 4) / 8 = 50.
void ExpectHandCountedPooledRows(const std::string& csv) {
  auto rows = ParseCsv(csv);
  ASSERT_EQ(rows.size(), 2u) << csv;
  const auto& x = rows["x"];
  EXPECT_EQ(x.at("runs"), "2");
  EXPECT_EQ(x.at("faults"), "2");
  EXPECT_EQ(x.at("faults_detected"), "1");
  EXPECT_DOUBLE_EQ(Num(x, "probability_of_detection"), 0.5);
  EXPECT_DOUBLE_EQ(Num(x, "mean_delay_s"), 2.0);
  EXPECT_DOUBLE_EQ(Num(x, "max_delay_s"), 2.0);
  EXPECT_EQ(x.at("false_alarms"), "2");
  EXPECT_EQ(x.at("nuisance_alarms"), "1");
  EXPECT_DOUBLE_EQ(Num(x, "fault_free_s"), 124.0);
  EXPECT_DOUBLE_EQ(Num(x, "nuisance_s"), 2.0);
  EXPECT_NEAR(Num(x, "false_alarms_per_hour"), 2.0 / (124.0 / 3600.0), 1e-9);
  EXPECT_EQ(x.at("tp"), "18");
  EXPECT_EQ(x.at("fp"), "2");
  EXPECT_EQ(x.at("tn"), "122");
  EXPECT_EQ(x.at("fn"), "8");
  EXPECT_NEAR(Num(x, "f1"), 36.0 / 46.0, 1e-12);
  EXPECT_EQ(x.at("nab_windows"), "4");
  EXPECT_NEAR(Num(x, "nab_starts_standard"), 100 * (0.890421266296 + 0.78) / 8, 1e-8);
  EXPECT_NEAR(Num(x, "nab_edges_standard"), 100 * (0.890421266296 + 2.56) / 8, 1e-8);

  const auto& y = rows["y"];
  EXPECT_EQ(y.at("runs"), "2");
  EXPECT_DOUBLE_EQ(Num(y, "probability_of_detection"), 0.5);
  EXPECT_DOUBLE_EQ(Num(y, "mean_delay_s"), 0.0);
  EXPECT_EQ(y.at("false_alarms"), "0");
  EXPECT_EQ(y.at("tp"), "2");
  EXPECT_EQ(y.at("fn"), "24");
  EXPECT_EQ(y.at("tn"), "124");
  EXPECT_NEAR(Num(y, "f1"), 4.0 / 28.0, 1e-12);
  EXPECT_NEAR(Num(y, "nab_starts_standard"), 50.0, 1e-9);
  EXPECT_NEAR(Num(y, "nab_edges_standard"), 50.0, 1e-9);
}

constexpr char kFlags[] = " --grace_s=0 --nab_window_s=10 --format=csv";

TEST_F(EvaluateManyTest, RunsDirPoolsTwoRunsToTheHandCountedFigures) {
  WriteTwoRuns();
  fs::create_directories(dir_ / "runs" / "figures");  // not a run: ignored
  const Result r = Run("--runs_dir=" + (dir_ / "runs").string() + kFlags);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ExpectHandCountedPooledRows(r.out);
}

TEST_F(EvaluateManyTest, RunsListGivesTheSameRowsAsTheFolder) {
  WriteTwoRuns();
  std::ofstream(dir_ / "runs.txt") << "# recording labels episodes\n"
                                   << "runs/a/recording.csv runs/a/labels.csv runs/a/episodes.csv\n"
                                   << "\n"
                                   << (dir_ / "runs/b/recording.csv").string() << "\truns/b/labels.csv "
                                   << "runs/b/episodes.csv  # absolute and relative paths mix\n";
  // Run from another folder: relative paths are the list file's, not the working directory's.
  const Result r = Run("--runs=" + (dir_ / "runs.txt").string() + kFlags);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ExpectHandCountedPooledRows(r.out);
}

TEST_F(EvaluateManyTest, JsonCarriesPooledRowsAndPerRunRowsWithBothNabConventions) {
  WriteTwoRuns();
  const Result r = Run("--runs_dir=" + (dir_ / "runs").string() +
                       " --grace_s=0 --nab_window_s=10 --format=json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("\"pooled\":[{\"detector\":\"x\",\"runs\":2,\"faults\":2,\"faults_detected\":1,"));
  EXPECT_THAT(r.out, HasSubstr("\"runs\":[{\"run\":\"a\","));
  EXPECT_THAT(r.out, HasSubstr("{\"run\":\"b\","));
  EXPECT_THAT(r.out, HasSubstr("\"convention\":\"episode_starts\""));
  EXPECT_THAT(r.out, HasSubstr("\"convention\":\"prediction_edges\""));
  // y is silent in b and still scored there: its missed fault is in its per-run row.
  EXPECT_THAT(r.out, HasSubstr("{\"detector\":\"y\",\"faults\":[{\"label_index\":0,\"name\":\"leak\",\"start_ns\":"
                               "10000000000,\"end_ns\":14000000000,\"detected\":false"));
  EXPECT_THAT(r.out, HasSubstr("\"nuisance_alarms\":1"));
}

TEST_F(EvaluateManyTest, TextShowsF1BesideDetectionForEveryDetector) {
  WriteTwoRuns();
  const Result r = Run("--runs_dir=" + (dir_ / "runs").string() + " --grace_s=0 --nab_window_s=10");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("2 runs pooled"));
  EXPECT_THAT(r.out, HasSubstr("detector y\n  faults: 1 of 2 detected (0.500), point-wise F1 0.143;"));
  EXPECT_THAT(r.out, HasSubstr("NAB by prediction edges (SKAB leaderboard)"));
}

TEST_F(EvaluateManyTest, ListErrorsNameTheFileAndLine) {
  WriteTwoRuns();
  const fs::path list = dir_ / "runs.txt";
  std::ofstream(list) << "runs/a/recording.csv runs/a/labels.csv runs/a/episodes.csv\n"
                      << "runs/b/recording.csv runs/b/labels.csv\n";
  Result r = Run("--runs=" + list.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(list.string() +
                               ":2: expected 3 or 4 paths (recording labels episodes [changepoints]), got 2"));

  // A run's file that does not read: the run, where it was listed, and the file's own line.
  std::ofstream(dir_ / "runs" / "b" / "labels.csv") << "start_ns,end_ns,kind,name\n1,2,leak,x\n";
  std::ofstream(list) << "runs/a/recording.csv runs/a/labels.csv runs/a/episodes.csv\n"
                      << "runs/b/recording.csv runs/b/labels.csv runs/b/episodes.csv\n";
  r = Run("--runs=" + list.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("run 'runs/b/recording.csv' (" + list.string() + ":2): " +
                               (dir_ / "runs/b/labels.csv").string() +
                               ":2:3: kind 'leak' is not fault, commanded_transient or nuisance"));

  std::ofstream(list) << "runs/a/recording.csv runs/a/labels.csv runs/a/missing.csv\n";
  r = Run("--runs=" + list.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("run 'runs/a/recording.csv' (" + list.string() + ":1): cannot open '" +
                               (dir_ / "runs/a/missing.csv").string() + "'"));
}

TEST_F(EvaluateManyTest, FolderErrorsNameTheRunAndTheMissingFile) {
  WriteTwoRuns();
  fs::remove(dir_ / "runs" / "b" / "episodes.csv");
  Result r = Run("--runs_dir=" + (dir_ / "runs").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("run 'b' (" + (dir_ / "runs" / "b").string() + "): no episodes.csv"));
  r = Run("--runs_dir=" + (dir_ / "runs").string() + " --episodes=" + (dir_ / "x.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--episodes is for one run"));
  r = Run("--runs_dir=" + (dir_ / "runs").string() + " --runs=" + (dir_ / "runs.txt").string());
  EXPECT_EQ(r.exit_code, 2);
}

TEST_F(EvaluateManyTest, ChangepointsFileReplacesTheLabelsForNabOnly) {
  WriteTwoRuns();
  // b's changepoints at 11 s and 30 s (zero-length fault labels, as skab_report.py writes SKAB's
  // changepoint column): x's false alarm at 30 s is now a detection at p = 0, and its fall at
  // 31 s is ignored (second in the window) by edges; point-wise figures stay.
  std::ofstream(dir_ / "runs" / "b" / "changepoints.csv") << "start_ns,end_ns,kind,name\n"
                                                           << Sec(11) << "," << Sec(11) << ",fault,cp\n"
                                                           << Sec(30) << "," << Sec(30) << ",fault,cp\n";
  const Result r = Run("--runs_dir=" + (dir_ / "runs").string() + kFlags);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto rows = ParseCsv(r.out);
  EXPECT_EQ(rows["x"].at("tp"), "18");
  EXPECT_EQ(rows["x"].at("false_alarms"), "2");
  // Starts: a raw A(0.2) - 1.11; b windows [11, 21] FN and [30, 40] hit at 0: raw -1 + 1.
  EXPECT_NEAR(Num(rows["x"], "nab_starts_standard"), 100 * (0.890421266296 - 1.11 + 4) / 8, 1e-8);
  // Edges: a raw A(0.2) + 1 - 0.22; b raw -1 + 1 (31 s ignored).
  EXPECT_NEAR(Num(rows["x"], "nab_edges_standard"), 100 * (0.890421266296 + 0.78 + 4) / 8, 1e-8);
}

TEST_F(EvaluateManyTest, OneRunFlagsStillScoreOneRunWithBothNabColumns) {
  WriteTwoRuns();
  const fs::path a = dir_ / "runs" / "a";
  const std::string one_run = "--recording=" + (a / "recording.csv").string() + " --labels=" +
                              (a / "labels.csv").string() + " --episodes=" + (a / "episodes.csv").string() + kFlags;
  Result r = Run(one_run);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto rows = ParseCsv(r.out);
  // Run a alone, x (see the hand counts above): starts 100 (A(0.2) - 1.11 + 2) / 4, edges
  // 100 (A(0.2) + 0.78 + 2) / 4.
  EXPECT_EQ(rows["x"].at("nuisance_alarms"), "1");
  EXPECT_NEAR(Num(rows["x"], "nab_starts_standard"), 100 * (0.890421266296 - 1.11 + 2) / 4, 1e-8);
  EXPECT_NEAR(Num(rows["x"], "nab_edges_standard"), 100 * (0.890421266296 + 0.78 + 2) / 4, 1e-8);

  // --changepoints: a changepoint at 61 s only; x's 61 s false alarm detects it at p = 0.
  std::ofstream(dir_ / "cp.csv") << "start_ns,end_ns,kind,name\n" << Sec(61) << "," << Sec(61) << ",fault,cp\n";
  r = Run(one_run + " --changepoints=" + (dir_ / "cp.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  rows = ParseCsv(r.out);
  EXPECT_EQ(rows["x"].at("nab_windows"), "1");
  EXPECT_EQ(rows["x"].at("tp"), "18");  // point-wise still against the labels
  // Starts: 22 s is a false positive, 61 s hits at p = 0: 100 (1 - 0.11 + 1) / 2.
  EXPECT_NEAR(Num(rows["x"], "nab_starts_standard"), 100 * (1 - 0.11 + 1) / 2, 1e-9);
}

TEST_F(EvaluateManyTest, HelpSaysTheListFormat) {
  const Result r = Run("--help");
  EXPECT_THAT(r.out + r.err, HasSubstr("`recording labels episodes [changepoints]`"));
  EXPECT_THAT(r.out + r.err, HasSubstr("--runs_dir"));
}

}  // namespace
