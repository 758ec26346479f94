#include "hotfire/eval/aggregate.h"

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "hotfire/eval/episode_scorer.h"
#include "hotfire/labels.h"

namespace hotfire::eval {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;
constexpr int64_t kHour = 3600 * kS;

std::vector<int64_t> Times1kHz(int64_t from_s, int64_t to_s) {
  std::vector<int64_t> t;
  for (int64_t ms = from_s * 1000; ms < to_s * 1000; ++ms) t.push_back(ms * kMs);
  return t;
}

RunScore ScoreRun(const Labels& labels, const std::vector<int64_t>& times, const std::vector<Episode>& episodes,
                  const ScoringOptions& options = {}) {
  absl::StatusOr<EpisodeScorer> scorer = EpisodeScorer::Create(options);
  EXPECT_TRUE(scorer.ok()) << scorer.status();
  absl::StatusOr<RunScore> run = scorer->Score(labels, times, episodes);
  EXPECT_TRUE(run.ok()) << run.status();
  return run.ok() ? *std::move(run) : RunScore{};
}

FaultResult Detected(int64_t delay_ns, bool by_open = false) {
  FaultResult f;
  f.detected = true;
  f.detected_by_open_episode = by_open;
  f.delay_ns = delay_ns;
  return f;
}

TEST(AggregateTest, SkabAggregateOfOneRunEqualsThatRun) {
  const RunScore run = ScoreRun({{10 * kS, 20 * kS, LabelKind::kFault, "leak"}}, Times1kHz(0, 60),
                                {{12 * kS, 21 * kS}, {40 * kS, 41 * kS}}, {.nab_window_ns = 5 * kS});
  const absl::StatusOr<SkabAggregate> agg = AggregateSkab({run});
  ASSERT_TRUE(agg.ok()) << agg.status();
  EXPECT_EQ(agg->runs, 1);
  EXPECT_EQ(agg->pointwise, run.pointwise);
  EXPECT_EQ(agg->pointwise.F1(), run.pointwise.F1());
  EXPECT_EQ(agg->nab.windows, run.nab.windows);
  EXPECT_EQ(agg->nab.false_positives, run.nab.false_positives);
  ASSERT_EQ(agg->nab.profiles.size(), run.nab.profiles.size());
  for (size_t p = 0; p < run.nab.profiles.size(); ++p) {
    EXPECT_EQ(agg->nab.profiles[p].profile, run.nab.profiles[p].profile);
    EXPECT_DOUBLE_EQ(agg->nab.profiles[p].Normalized(), run.nab.profiles[p].Normalized());
  }

  const DetectionSummary s = SummarizeDetections({run});
  EXPECT_EQ(s.faults, 1);
  EXPECT_EQ(s.faults_detected, 1);
  EXPECT_DOUBLE_EQ(s.probability_of_detection, 1.0);
  EXPECT_DOUBLE_EQ(s.mean_delay_s, run.MeanDelaySeconds());
  EXPECT_DOUBLE_EQ(s.false_alarms_per_hour, run.FalseAlarmsPerHour());
}

TEST(AggregateTest, SkabAggregateSumsCountsAndNormalisesThePooledNabScore) {
  // Run A: fault 10-20 s detected right at its start and its end (NAB windows of 5 s); 30 s long.
  const RunScore a = ScoreRun({{10 * kS, 20 * kS, LabelKind::kFault, "leak"}}, Times1kHz(0, 30),
                              {{10 * kS, 10 * kS}, {20 * kS, 20 * kS}}, {.nab_window_ns = 5 * kS});
  // Run B: fault 5-6 s never detected, one false alarm at 15 s.
  const RunScore b = ScoreRun({{5 * kS, 6 * kS, LabelKind::kFault, "leak"}}, Times1kHz(0, 20),
                              {{15 * kS, 15 * kS}}, {.nab_window_ns = 5 * kS});
  const absl::StatusOr<SkabAggregate> agg = AggregateSkab({a, b});
  ASSERT_TRUE(agg.ok()) << agg.status();
  EXPECT_EQ(agg->runs, 2);
  // Point-wise: A has TP 2 (10 s and 20 s), FN 10001 - 2, FP 0, TN 30000 - 10001;
  // B has TP 0, FN 1001, FP 1, TN 20000 - 1001 - 1.
  EXPECT_EQ(agg->pointwise.true_positives, 2);
  EXPECT_EQ(agg->pointwise.false_negatives, 9999 + 1001);
  EXPECT_EQ(agg->pointwise.false_positives, 1);
  EXPECT_EQ(agg->pointwise.true_negatives, 19999 + 18998);
  EXPECT_DOUBLE_EQ(agg->pointwise.F1(), 4.0 / (4.0 + 1 + 11000));
  // NAB, Standard: A raw 2, null -2, perfect 2 (100); B raw -2 - 0.11, null -2, perfect 2 (-2.75).
  // Pooled: 100 (-0.11 + 4) / 8 = 48.625, which here equals the mean of the two, and LowFN pools
  // A (2, -4, 2) with B (-4.11, -4, 2): 100 (-2.11 + 8) / 12.
  EXPECT_NEAR(agg->nab.profiles[0].Normalized(), 100.0 * 3.89 / 8, 1e-9);
  EXPECT_NEAR(agg->nab.profiles[2].Normalized(), 100.0 * 5.89 / 12, 1e-9);
  EXPECT_EQ(agg->nab.windows, 4);
  EXPECT_EQ(agg->nab.true_positives, 2);
  EXPECT_EQ(agg->nab.false_negatives, 2);
  EXPECT_EQ(agg->nab.false_positives, 1);
}

TEST(AggregateTest, PooledNabDiffersFromTheMeanOfPerRunScoresWhenWindowCountsDiffer) {
  RunScore a;
  a.nab.windows = 1;
  a.nab.profiles = {NabProfileScore{"standard", 1.0, -1.0, 1.0}};  // 100
  RunScore b;
  b.nab.windows = 2;
  b.nab.profiles = {NabProfileScore{"standard", -2.11, -2.0, 2.0}};  // -2.75
  const absl::StatusOr<SkabAggregate> agg = AggregateSkab({a, b});
  ASSERT_TRUE(agg.ok()) << agg.status();
  EXPECT_NEAR(agg->nab.profiles[0].Normalized(), 100.0 * 1.89 / 6, 1e-9);  // 31.5, not 48.625
}

TEST(AggregateTest, SkabAggregateRejectsRunsScoredWithDifferentProfiles) {
  RunScore a;
  a.nab.profiles = {NabProfileScore{"standard", 0.0, 0.0, 0.0}};
  RunScore b;
  b.nab.profiles = {NabProfileScore{"low_fp", 0.0, 0.0, 0.0}};
  const absl::StatusOr<SkabAggregate> agg = AggregateSkab({a, b});
  EXPECT_EQ(agg.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(agg.status().message().find("runs[1]"), std::string::npos) << agg.status();
}

TEST(AggregateTest, SummarizeDetectionsPoolsFaultsDelaysAndFaultFreeTime) {
  RunScore a;
  a.faults = {Detected(1 * kS), Detected(3 * kS)};
  a.false_alarms = 2;
  a.transient_alarms = 1;
  a.fault_free_ns = kHour;
  a.nuisance_alarms = 1;
  a.nuisance_ns = 2 * kS;
  RunScore b;
  b.faults = {FaultResult{}, Detected(5 * kS)};
  b.false_alarms = 1;
  b.fault_free_ns = kHour / 2;
  b.nuisance_ns = 3 * kS;
  RunScore c;
  c.faults = {Detected(0, /*by_open=*/true)};
  const DetectionSummary s = SummarizeDetections({a, b, c});
  EXPECT_EQ(s.runs, 3);
  EXPECT_EQ(s.faults, 5);
  EXPECT_EQ(s.faults_detected, 4);
  EXPECT_EQ(s.faults_detected_by_open_episode, 1);
  EXPECT_DOUBLE_EQ(s.probability_of_detection, 0.8);
  EXPECT_DOUBLE_EQ(s.mean_delay_s, (1.0 + 3.0 + 5.0 + 0.0) / 4);
  EXPECT_DOUBLE_EQ(s.max_delay_s, 5.0);
  EXPECT_EQ(s.false_alarms, 3);
  EXPECT_EQ(s.transient_alarms, 1);
  EXPECT_EQ(s.fault_free_ns, kHour + kHour / 2);
  EXPECT_DOUBLE_EQ(s.false_alarms_per_hour, 2.0);
  EXPECT_EQ(s.nuisance_alarms, 1);
  EXPECT_EQ(s.nuisance_ns, 5 * kS);
}

// Two 1 Hz runs, NAB windows of 10 s, Standard profile.
//   Run a: fault 20-40 s over 100 s, episode 22-39 s. Edges 22 (p = 0.2 of [20, 30]) and 40
//          (p = 0 of [40, 50]): raw A(0.2) + 1, null -2, perfect 2.
//   Run b: fault 10-12 s over 50 s (windows [10, 20] and [20, 22] trimmed, open at 20), episode
//          30-30 s: edges 30 and 31, two false positives: raw -1 - 1 - 0.22, null -2, perfect 2.
//   Pooled: 100 (A(0.2) + 1 - 2.22 + 4) / 8, A(0.2) = 0.890421266296 (see episode_scorer_test).
TEST(AggregateTest, SkabAggregatePoolsNabByEdgesLikeNabByStarts) {
  const ScoringOptions options{.detection_grace_ns = 0, .nab_window_ns = 10 * kS};
  std::vector<int64_t> t100, t50;
  for (int64_t i = 0; i < 100; ++i) t100.push_back(i * kS);
  for (int64_t i = 0; i < 50; ++i) t50.push_back(i * kS);
  const RunScore a = ScoreRun({{20 * kS, 40 * kS, LabelKind::kFault, "leak"}}, t100, {{22 * kS, 39 * kS}}, options);
  const RunScore b = ScoreRun({{10 * kS, 12 * kS, LabelKind::kFault, "leak"}}, t50, {{30 * kS, 30 * kS}}, options);
  const absl::StatusOr<SkabAggregate> agg = AggregateSkab({a, b});
  ASSERT_TRUE(agg.ok()) << agg.status();
  EXPECT_EQ(agg->nab_edges.windows, 4);
  EXPECT_EQ(agg->nab_edges.true_positives, 2);
  EXPECT_EQ(agg->nab_edges.false_positives, 2);
  EXPECT_NEAR(agg->nab_edges.profiles[0].raw, 0.890421266296 + 1 - 2.22, 1e-11);
  EXPECT_NEAR(agg->nab_edges.profiles[0].Normalized(), 100 * (0.890421266296 + 1 - 2.22 + 4) / 8, 1e-9);
  // By starts run a detects only the start (22 s) and run b raises one false positive:
  // 100 (A(0.2) - 1 - 1 - 1 - 0.11 + 4) / 8.
  EXPECT_NEAR(agg->nab.profiles[0].Normalized(), 100 * (0.890421266296 - 3.11 + 4) / 8, 1e-9);
}

TEST(AggregateTest, SummaryOfNoRunsIsUndefinedNotZero) {
  const DetectionSummary s = SummarizeDetections({});
  EXPECT_EQ(s.runs, 0);
  EXPECT_TRUE(std::isnan(s.probability_of_detection));
  EXPECT_TRUE(std::isnan(s.mean_delay_s));
  EXPECT_TRUE(std::isnan(s.max_delay_s));
  EXPECT_TRUE(std::isnan(s.false_alarms_per_hour));
  const absl::StatusOr<SkabAggregate> agg = AggregateSkab({});
  ASSERT_TRUE(agg.ok());
  EXPECT_EQ(agg->runs, 0);
  EXPECT_EQ(agg->pointwise.total(), 0);
}

}  // namespace
}  // namespace hotfire::eval
