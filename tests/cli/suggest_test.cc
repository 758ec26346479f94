// The "did you mean" of the command line (clients/cli/suggest.h), in process: the edit distance
// against hand-counted values and a naive recursive definition, and which names are suggested.
#include "suggest.h"

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

using hotfire::cli::EditDistance;
using hotfire::cli::Suggest;

// The optimal-string-alignment distance straight from its recursive definition (exponential:
// short strings only), an independent reference for the three-row dynamic programme.
size_t NaiveDistance(const std::string& a, const std::string& b, size_t i, size_t j) {
  if (i == 0) return j;
  if (j == 0) return i;
  size_t best = std::min({NaiveDistance(a, b, i - 1, j) + 1, NaiveDistance(a, b, i, j - 1) + 1,
                          NaiveDistance(a, b, i - 1, j - 1) + (a[i - 1] == b[j - 1] ? 0 : 1)});
  if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
    best = std::min(best, NaiveDistance(a, b, i - 2, j - 2) + 1);
  }
  return best;
}

TEST(EditDistanceTest, HandCountedCases) {
  EXPECT_EQ(EditDistance("", ""), 0u);
  EXPECT_EQ(EditDistance("", "abc"), 3u);
  EXPECT_EQ(EditDistance("abc", ""), 3u);
  EXPECT_EQ(EditDistance("recording", "recording"), 0u);
  EXPECT_EQ(EditDistance("recodring", "recording"), 1u);  // one swap of neighbours
  EXPECT_EQ(EditDistance("recordin", "recording"), 1u);   // one insertion
  EXPECT_EQ(EditDistance("recordings", "recording"), 1u);  // one deletion
  EXPECT_EQ(EditDistance("formt", "format"), 1u);
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3u);  // the textbook example: k->s, e->i, +g
  EXPECT_EQ(EditDistance("ca", "abc"), 3u);  // OSA (not full Damerau): no edit of a swapped pair
  // Only one letter can line up (the t before "e"): 5 substitutions, 2 insertions.
  EXPECT_EQ(EditDistance("detect", "simulate"), 7u);
}

TEST(EditDistanceTest, EqualsTheRecursiveDefinitionOnRandomShortStrings) {
  std::mt19937 random(14);
  std::uniform_int_distribution<int> length(0, 7), letter(0, 3);  // 4 letters: many coincidences and swaps
  for (int trial = 0; trial < 2000; ++trial) {
    std::string a(length(random), 'a'), b(length(random), 'a');
    for (char& c : a) c = static_cast<char>('a' + letter(random));
    for (char& c : b) c = static_cast<char>('a' + letter(random));
    ASSERT_EQ(EditDistance(a, b), NaiveDistance(a, b, a.size(), b.size())) << "'" << a << "' vs '" << b << "'";
    ASSERT_EQ(EditDistance(a, b), EditDistance(b, a)) << "'" << a << "' vs '" << b << "'";
  }
}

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
