// The "did you mean" of the command line (clients/cli/suggest.h), in process: which names are
// suggested (the edit distance itself: tests/cmdline/suggest_test.cc).
#include "suggest.h"

#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

using hotfire::cli::Suggest;

TEST(SuggestTest, TheNearestKnownNameWithinTheAllowance) {
  const std::vector<std::string> flags = {"recording", "config", "out_dir", "outputs", "episodes", "format", "quiet"};
  EXPECT_EQ(Suggest("recodring", flags), "recording");
  EXPECT_EQ(Suggest("confg", flags), "config");
  EXPECT_EQ(Suggest("outdir", flags), "out_dir");
  EXPECT_EQ(Suggest("quite", flags), "quiet");
  EXPECT_EQ(Suggest("frobnicate", flags), std::nullopt);  // nothing near
  EXPECT_EQ(Suggest("recording", flags), std::nullopt);   // not a typo
  // Three letters allow one edit: "cfg" is three edits from "config".
  EXPECT_EQ(Suggest("cfg", {"config"}), std::nullopt);
  EXPECT_EQ(Suggest("ab", {"abc"}), "abc");
  // Ties go to the first known name.
  EXPECT_EQ(Suggest("cat", {"bat", "hat"}), "bat");
}

TEST(SuggestTest, TheOldPrefixedFlagsSuggestTheirNewNames) {
  const std::vector<std::string> evaluate = {"format", "detector", "skip_samples", "grace_s"};
  EXPECT_EQ(Suggest("eval_format", evaluate), "format");
  EXPECT_EQ(Suggest("eval_skip_samples", evaluate), "skip_samples");
  EXPECT_EQ(Suggest("sim_duration_s", {"duration_s", "seed"}), "duration_s");
  EXPECT_EQ(Suggest("detect_outputs", {"outputs", "out_dir"}), "outputs");
  EXPECT_EQ(Suggest("tune_threads", {"threads"}), "threads");
}

TEST(SuggestTest, CommandNames) {
  const std::vector<std::string> commands = {"simulate", "detect", "evaluate", "tune", "config",
                                             "replay",   "sessions", "watch",  "tenants"};
  EXPECT_EQ(Suggest("detcet", commands), "detect");
  EXPECT_EQ(Suggest("sesions", commands), "sessions");
  EXPECT_EQ(Suggest("evalute", commands), "evaluate");
  EXPECT_EQ(Suggest("frobnicate", commands), std::nullopt);
}

}  // namespace
