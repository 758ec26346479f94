#include "hotfire/eval/run_list.h"

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::eval {
namespace {

TEST(RunListTest, ReadsThreeOrFourPathsPerLineRelativeToTheListFile) {
  const absl::StatusOr<std::vector<RunFiles>> runs = ParseRunList(
      "# recording labels episodes [changepoints]\n"
      "\n"
      "a/recording.csv a/labels.csv a/episodes.csv   # first run\n"
      "  /abs/r.csv\t/abs/l.csv ../e.csv /abs/cp.csv\r\n"
      "   # only a comment\n",
      "/data/lists/runs.txt");
  ASSERT_TRUE(runs.ok()) << runs.status();
  ASSERT_EQ(runs->size(), 2u);
  EXPECT_EQ((*runs)[0], (RunFiles{.name = "a/recording.csv",
                                  .source = "/data/lists/runs.txt:3",
                                  .recording = "/data/lists/a/recording.csv",
                                  .labels = "/data/lists/a/labels.csv",
                                  .episodes = "/data/lists/a/episodes.csv",
                                  .changepoints = ""}));
  EXPECT_EQ((*runs)[1], (RunFiles{.name = "/abs/r.csv",
                                  .source = "/data/lists/runs.txt:4",
                                  .recording = "/abs/r.csv",
                                  .labels = "/abs/l.csv",
                                  .episodes = "/data/e.csv",
                                  .changepoints = "/abs/cp.csv"}));
}

TEST(RunListTest, ListInTheWorkingDirectoryKeepsRelativePathsAsWritten) {
  const absl::StatusOr<std::vector<RunFiles>> runs = ParseRunList("r.csv l.csv e.csv\n", "runs.txt");
  ASSERT_TRUE(runs.ok()) << runs.status();
  EXPECT_EQ((*runs)[0].recording, "r.csv");
  EXPECT_EQ((*runs)[0].episodes, "e.csv");
}

TEST(RunListTest, NamesTheFileAndLineOfALineWithTheWrongNumberOfPaths) {
  absl::StatusOr<std::vector<RunFiles>> runs = ParseRunList("r.csv l.csv e.csv\n# ok\nr2.csv l2.csv\n", "runs.txt");
  EXPECT_EQ(runs.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(runs.status().message()),
            "runs.txt:3: expected 3 or 4 paths (recording labels episodes [changepoints]), got 2");
  runs = ParseRunList("r.csv l.csv e.csv cp.csv extra.csv\n", "runs.txt");
  EXPECT_EQ(std::string(runs.status().message()),
            "runs.txt:1: expected 3 or 4 paths (recording labels episodes [changepoints]), got 5");
}

TEST(RunListTest, RefusesAListWithoutRuns) {
  const absl::StatusOr<std::vector<RunFiles>> runs = ParseRunList("# nothing yet\n\n", "runs.txt");
  EXPECT_EQ(runs.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(runs.status().message()), "runs.txt: no runs (every line is empty or a comment)");
}

}  // namespace
}  // namespace hotfire::eval
