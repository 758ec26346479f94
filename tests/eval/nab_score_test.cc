#include "hotfire/eval/nab_score.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::eval {
namespace {

using ::testing::HasSubstr;

constexpr int64_t kS = 1'000'000'000;

const NabProfile kStandard{"standard", 1.0, -0.11, -1.0};
const NabProfile kLowFp{"low_fp", 1.0, -0.22, -1.0};
const NabProfile kLowFn{"low_fn", 1.0, -0.11, -2.0};

TEST(NabScoreTest, DefaultProfilesAreSkabsStandardLowFpLowFn) {
  const std::vector<NabProfile> p = DefaultNabProfiles();
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[0].name, "standard");
  EXPECT_EQ(p[0].a_tp, 1.0);
  EXPECT_EQ(p[0].a_fp, -0.11);
  EXPECT_EQ(p[0].a_fn, -1.0);
  EXPECT_EQ(p[1].name, "low_fp");
  EXPECT_EQ(p[1].a_fp, -0.22);
  EXPECT_EQ(p[1].a_fn, -1.0);
  EXPECT_EQ(p[2].name, "low_fn");
  EXPECT_EQ(p[2].a_fp, -0.11);
  EXPECT_EQ(p[2].a_fn, -2.0);
  EXPECT_TRUE(ValidateNabProfiles(p).ok());
}

TEST(NabScoreTest, ValidationRejectsBadProfilesNamingTheField) {
  struct Case {
    std::vector<NabProfile> profiles;
    const char* message;
  };
  const Case cases[] = {
      {{}, "nab_profiles: must not be empty"},
      {{{"", 1, -0.1, -1}}, "nab_profiles[0].name: must not be empty"},
      {{{"a", 1, -0.1, -1}, {"a", 1, -0.1, -1}}, "nab_profiles[1].name: must be unique, got 'a'"},
      {{{"a", 0, -0.1, -1}}, "nab_profiles[0].a_tp: must be finite and > 0, got 0"},
      {{{"a", 1, 0.5, -1}}, "nab_profiles[0].a_fp: must be finite and <= 0, got 0.5"},
      {{{"a", 1, -0.1, 1}}, "nab_profiles[0].a_fn: must be finite and < 0, got 1"},
      {{{"a", std::numeric_limits<double>::quiet_NaN(), -0.1, -1}}, "nab_profiles[0].a_tp"},
  };
  for (const Case& c : cases) {
    const absl::Status s = ValidateNabProfiles(c.profiles);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << c.message;
    EXPECT_THAT(s.message(), HasSubstr(c.message));
  }
}

TEST(NabScoreTest, WindowsOpenToTheRightOfSortedDistinctChangepoints) {
  const std::vector<NabWindow> w = MakeNabWindows({50 * kS, 10 * kS, 10 * kS}, 5 * kS);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0], (NabWindow{10 * kS, 10 * kS, 15 * kS, false}));
  EXPECT_EQ(w[1], (NabWindow{50 * kS, 50 * kS, 55 * kS, false}));
}

TEST(NabScoreTest, OverlappingWindowIsTrimmedToStartWhereThePreviousEnds) {
  const std::vector<NabWindow> w = MakeNabWindows({10 * kS, 12 * kS, 30 * kS}, 5 * kS);
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[1], (NabWindow{12 * kS, 15 * kS, 17 * kS, true}));
  EXPECT_FALSE(w[1].Contains(15 * kS));  // the shared instant belongs to the earlier window
  EXPECT_TRUE(w[0].Contains(15 * kS));
  EXPECT_TRUE(w[1].Contains(15 * kS + 1));
  EXPECT_EQ(w[2], (NabWindow{30 * kS, 30 * kS, 35 * kS, false}));
}

TEST(NabScoreTest, SkabScoreIsATpAtWindowStartAndAFpAtItsEnd) {
  EXPECT_DOUBLE_EQ(NabTruePositiveScore(0.0, kStandard, NabScoreFunction::kSkab), 1.0);
  EXPECT_DOUBLE_EQ(NabTruePositiveScore(1.0, kStandard, NabScoreFunction::kSkab), -0.11);
  EXPECT_DOUBLE_EQ(NabTruePositiveScore(1.0, kLowFp, NabScoreFunction::kSkab), -0.22);
}

TEST(NabScoreTest, SkabScoreMatchesTsadsThousandPointCurve) {
  // Values of tsad's my_scale curve, y[k] with k = int(1000 p), evaluated independently in Python.
  EXPECT_NEAR(NabTruePositiveScore(0.4, kStandard, NabScoreFunction::kSkab), 0.6284005289619247, 1e-12);
  EXPECT_NEAR(NabTruePositiveScore(0.5, kStandard, NabScoreFunction::kSkab), 0.44404850713138366, 1e-12);
  EXPECT_NEAR(NabTruePositiveScore(0.5, kLowFp, NabScoreFunction::kSkab), 0.3889542150453045, 1e-12);
  EXPECT_NEAR(NabTruePositiveScore(2.0 / 60, kStandard, NabScoreFunction::kSkab), 0.989019919985301, 1e-12);
  // The last thousandth of the window already scores A_FP (k clamps to 999).
  EXPECT_DOUBLE_EQ(NabTruePositiveScore(0.9995, kStandard, NabScoreFunction::kSkab), -0.11);
}

TEST(NabScoreTest, NabSigmoidIsLavinAndAhmadsScaledSigmoid) {
  // 2 / (1 + exp(5 y)) - 1 with y = p - 1.
  EXPECT_NEAR(NabTruePositiveScore(0.0, kStandard, NabScoreFunction::kNabSigmoid), 0.9866142981514305, 1e-12);
  EXPECT_NEAR(NabTruePositiveScore(0.5, kStandard, NabScoreFunction::kNabSigmoid), 0.8482836399575131, 1e-12);
  EXPECT_NEAR(NabTruePositiveScore(1.0, kStandard, NabScoreFunction::kNabSigmoid), 0.0, 1e-15);
}

class NabMonotoneTest : public testing::TestWithParam<NabScoreFunction> {};

TEST_P(NabMonotoneTest, EarlierDetectionsNeverScoreLess) {
  double previous = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= 200; ++i) {
    const double a = NabTruePositiveScore(i / 200.0, kStandard, GetParam());
    EXPECT_LE(a, previous) << "p = " << i / 200.0;
    previous = a;
  }
  EXPECT_GT(NabTruePositiveScore(0.0, kStandard, GetParam()), NabTruePositiveScore(0.9, kStandard, GetParam()));
}

INSTANTIATE_TEST_SUITE_P(Functions, NabMonotoneTest,
                         testing::Values(NabScoreFunction::kSkab, NabScoreFunction::kNabSigmoid));

// Changepoints every 100 s starting at 10 s, windows of 20 s.
std::vector<NabWindow> SpacedWindows(int n) {
  std::vector<int64_t> cps;
  for (int i = 0; i < n; ++i) cps.push_back((10 + 100 * i) * kS);
  return MakeNabWindows(cps, 20 * kS);
}

class NabReferenceDetectorsTest : public testing::TestWithParam<int> {};

TEST_P(NabReferenceDetectorsTest, NullDetectorScoresZeroAndPerfectDetectorScoresHundred) {
  const int n = GetParam();
  const std::vector<NabWindow> windows = SpacedWindows(n);
  const NabResult null = ScoreNab(windows, {}, DefaultNabProfiles(), NabScoreFunction::kSkab);
  EXPECT_EQ(null.false_negatives, n);
  std::vector<int64_t> at_changepoints;
  for (const NabWindow& w : windows) at_changepoints.push_back(w.changepoint_ns);
  const NabResult perfect = ScoreNab(windows, at_changepoints, DefaultNabProfiles(), NabScoreFunction::kSkab);
  EXPECT_EQ(perfect.true_positives, n);
  ASSERT_EQ(null.profiles.size(), 3u);
  for (int p = 0; p < 3; ++p) {
    EXPECT_NEAR(null.profiles[p].Normalized(), 0.0, 1e-12) << null.profiles[p].profile;
    EXPECT_NEAR(perfect.profiles[p].Normalized(), 100.0, 1e-12) << perfect.profiles[p].profile;
  }
}

INSTANTIATE_TEST_SUITE_P(WindowCounts, NabReferenceDetectorsTest, testing::Values(1, 2, 7));

TEST(NabScoreTest, DetectionAtWindowEndScoresLessThanAtItsStart) {
  const std::vector<NabWindow> windows = SpacedWindows(1);  // [10 s, 30 s]
  const NabResult early = ScoreNab(windows, {10 * kS}, {kStandard}, NabScoreFunction::kSkab);
  const NabResult late = ScoreNab(windows, {30 * kS}, {kStandard}, NabScoreFunction::kSkab);
  EXPECT_EQ(early.true_positives, 1);
  EXPECT_EQ(late.true_positives, 1);
  EXPECT_DOUBLE_EQ(early.profiles[0].raw, 1.0);
  EXPECT_DOUBLE_EQ(late.profiles[0].raw, -0.11);
  EXPECT_LT(late.profiles[0].Normalized(), early.profiles[0].Normalized());
  EXPECT_DOUBLE_EQ(late.profiles[0].Normalized(), 100.0 * 0.89 / 2);
}

TEST(NabScoreTest, OnlyTheFirstDetectionInAWindowCounts) {
  const std::vector<NabWindow> windows = SpacedWindows(1);  // [10 s, 30 s]
  const NabResult r = ScoreNab(windows, {28 * kS, 18 * kS, 20 * kS}, {kStandard}, NabScoreFunction::kSkab);
  EXPECT_EQ(r.true_positives, 1);
  EXPECT_EQ(r.ignored_detections, 2);
  EXPECT_EQ(r.false_positives, 0);
  EXPECT_NEAR(r.profiles[0].raw, 0.6284005289619247, 1e-12);  // p = 8/20 = 0.4
}

TEST(NabScoreTest, ScoresDetectionsOutsideWindowsAsFalsePositivesByHand) {
  const std::vector<NabWindow> windows = SpacedWindows(1);  // [10 s, 30 s]
  const NabResult r = ScoreNab(windows, {5 * kS, 10 * kS, 31 * kS}, {kStandard, kLowFp, kLowFn},
                               NabScoreFunction::kSkab);
  EXPECT_EQ(r.windows, 1);
  EXPECT_EQ(r.true_positives, 1);
  EXPECT_EQ(r.false_positives, 2);
  EXPECT_EQ(r.false_negatives, 0);
  EXPECT_NEAR(r.profiles[0].raw, 1.0 - 2 * 0.11, 1e-12);
  EXPECT_NEAR(r.profiles[0].Normalized(), 100.0 * (0.78 + 1) / 2, 1e-9);
  EXPECT_NEAR(r.profiles[1].Normalized(), 100.0 * (0.56 + 1) / 2, 1e-9);
  EXPECT_NEAR(r.profiles[2].Normalized(), 100.0 * (0.78 + 2) / 3, 1e-9);
}

TEST(NabScoreTest, LowFpPenalisesFalsePositivesMoreAndLowFnRewardsDetectionsMore) {
  // Two windows: one detected at its start, one missed; two false positives.
  const std::vector<NabWindow> windows = SpacedWindows(2);  // [10, 30], [110, 130]
  const NabResult r =
      ScoreNab(windows, {10 * kS, 50 * kS, 60 * kS}, {kStandard, kLowFp, kLowFn}, NabScoreFunction::kSkab);
  EXPECT_EQ(r.false_negatives, 1);
  EXPECT_EQ(r.false_positives, 2);
  // Standard: raw 1 - 1 - 0.22, null -2, perfect 2.
  EXPECT_NEAR(r.profiles[0].Normalized(), 100.0 * 1.78 / 4, 1e-9);
  // LowFP: raw 1 - 1 - 0.44.
  EXPECT_NEAR(r.profiles[1].Normalized(), 100.0 * 1.56 / 4, 1e-9);
  // LowFN: raw 1 - 2 - 0.22, null -4, perfect 2.
  EXPECT_NEAR(r.profiles[2].Normalized(), 100.0 * 2.78 / 6, 1e-9);
  EXPECT_LT(r.profiles[1].Normalized(), r.profiles[0].Normalized());
  EXPECT_GT(r.profiles[2].Normalized(), r.profiles[0].Normalized());
}

TEST(NabScoreTest, DetectionInATrimmedWindowIsPositionedInTheTrimmedWindow) {
  // Windows [10, 30] and, for the changepoint at 20 s, [20, 40] trimmed to (30, 40].
  const std::vector<NabWindow> windows = MakeNabWindows({10 * kS, 20 * kS}, 20 * kS);
  ASSERT_EQ(windows.size(), 2u);
  EXPECT_EQ(windows[1], (NabWindow{20 * kS, 30 * kS, 40 * kS, true}));
  const NabResult r = ScoreNab(windows, {12 * kS, 34 * kS}, {kStandard}, NabScoreFunction::kSkab);
  EXPECT_EQ(r.true_positives, 2);
  // 12 s: p = 2/20 = 0.1 (tsad's y[100]); 34 s: p = 4/10 = 0.4 in (30, 40] (y[400]).
  EXPECT_NEAR(r.profiles[0].raw, 0.95939234842602 + 0.6284005289619247, 1e-12);
}

TEST(NabScoreTest, WithoutWindowsTheNormalisedScoreIsNaN) {
  const NabResult r = ScoreNab({}, {5 * kS}, {kStandard}, NabScoreFunction::kSkab);
  EXPECT_EQ(r.false_positives, 1);
  EXPECT_DOUBLE_EQ(r.profiles[0].raw, -0.11);
  EXPECT_TRUE(std::isnan(r.profiles[0].Normalized()));
}

TEST(NabScoreTest, AccumulateSumsCountsAndScoresBeforeNormalising) {
  const NabResult a = ScoreNab(SpacedWindows(1), {10 * kS}, {kStandard}, NabScoreFunction::kSkab);
  const NabResult b = ScoreNab(SpacedWindows(2), {500 * kS}, {kStandard}, NabScoreFunction::kSkab);
  NabResult total;
  ASSERT_TRUE(AccumulateNab(a, &total).ok());
  ASSERT_TRUE(AccumulateNab(b, &total).ok());
  EXPECT_EQ(total.windows, 3);
  EXPECT_EQ(total.true_positives, 1);
  EXPECT_EQ(total.false_negatives, 2);
  EXPECT_EQ(total.false_positives, 1);
  ASSERT_EQ(total.profiles.size(), 1u);
  EXPECT_NEAR(total.profiles[0].raw, 1.0 - 2.0 - 0.11, 1e-12);
  EXPECT_DOUBLE_EQ(total.profiles[0].null_score, -3.0);
  EXPECT_DOUBLE_EQ(total.profiles[0].perfect_score, 3.0);
  EXPECT_NEAR(total.profiles[0].Normalized(), 100.0 * 1.89 / 6, 1e-9);  // not the mean of 100 and -2.75
}

TEST(NabScoreTest, AccumulateRejectsDifferentProfiles) {
  const NabResult a = ScoreNab(SpacedWindows(1), {}, {kStandard}, NabScoreFunction::kSkab);
  const NabResult b = ScoreNab(SpacedWindows(1), {}, {kLowFp}, NabScoreFunction::kSkab);
  const NabResult c = ScoreNab(SpacedWindows(1), {}, {kStandard, kLowFp}, NabScoreFunction::kSkab);
  NabResult total;
  ASSERT_TRUE(AccumulateNab(a, &total).ok());
  EXPECT_EQ(AccumulateNab(b, &total).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(AccumulateNab(c, &total).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace hotfire::eval
