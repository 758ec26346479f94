#include "hotfire/eval/episode_scorer.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/labels.h"

namespace hotfire::eval {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;

// Sample times every millisecond from from_s (inclusive) to to_s (exclusive).
std::vector<int64_t> Times1kHz(int64_t from_s, int64_t to_s) {
  std::vector<int64_t> t;
  for (int64_t ms = from_s * 1000; ms < to_s * 1000; ++ms) t.push_back(ms * kMs);
  return t;
}

LabelInterval Fault(int64_t start_ns, int64_t end_ns) { return {start_ns, end_ns, LabelKind::kFault, "leak"}; }
LabelInterval Transient(int64_t start_ns, int64_t end_ns) {
  return {start_ns, end_ns, LabelKind::kCommandedTransient, "stop"};
}

EpisodeScorer MakeScorer(ScoringOptions options = {}) {
  absl::StatusOr<EpisodeScorer> scorer = EpisodeScorer::Create(std::move(options));
  EXPECT_TRUE(scorer.ok()) << scorer.status();
  return *std::move(scorer);
}

RunScore MustScore(const EpisodeScorer& scorer, const Labels& labels, const std::vector<int64_t>& times,
                   const std::vector<Episode>& episodes) {
  absl::StatusOr<RunScore> score = scorer.Score(labels, times, episodes);
  EXPECT_TRUE(score.ok()) << score.status();
  return score.ok() ? *std::move(score) : RunScore{};
}

// The brief's hand-built case: one fault 10-20 s, episodes at 12-21 s and 40-40.5 s, 1 kHz for
// 60 s, NAB windows of 5 s so that both changepoints have their own window.
TEST(EpisodeScorerTest, ScoresOneFaultOneDetectionOneFalseAlarmByHand) {
  const EpisodeScorer scorer = MakeScorer({.nab_window_ns = 5 * kS});
  const RunScore r = MustScore(scorer, {Fault(10 * kS, 20 * kS)}, Times1kHz(0, 60),
                               {{12 * kS, 21 * kS}, {40 * kS, 40500 * kMs}});
  ASSERT_EQ(r.faults.size(), 1u);
  EXPECT_TRUE(r.faults[0].detected);
  EXPECT_FALSE(r.faults[0].detected_by_open_episode);
  EXPECT_EQ(r.faults[0].delay_ns, 2 * kS);
  EXPECT_DOUBLE_EQ(r.faults[0].DelaySeconds(), 2.0);
  EXPECT_EQ(r.faults[0].alarms_in_window, 1);
  EXPECT_EQ(r.FaultsDetected(), 1);
  EXPECT_DOUBLE_EQ(r.MeanDelaySeconds(), 2.0);

  EXPECT_THAT(r.episode_classes, ElementsAre(EpisodeClass::kFaultWindow, EpisodeClass::kFalseAlarm));
  EXPECT_EQ(r.false_alarms, 1);
  EXPECT_EQ(r.fault_window_alarms, 1);
  EXPECT_EQ(r.transient_alarms, 0);
  EXPECT_EQ(r.episodes_not_scored, 0);

  // Scored span [0, 59.999 s]; fault window [10, 21] s takes 11 s of it.
  EXPECT_EQ(r.scored_ns, 59999 * kMs);
  EXPECT_EQ(r.fault_free_ns, 48999 * kMs);
  EXPECT_NEAR(r.FalseAlarmsPerHour(), 3600.0 / 48.999, 1e-9);

  // Fault samples 10.000..20.000 s: 10001. Episode 1 covers 12.000..21.000 s: 8001 inside the
  // fault, 1000 after it; episode 2 covers 40.000..40.500 s: 501.
  EXPECT_EQ(r.pointwise.true_positives, 8001);
  EXPECT_EQ(r.pointwise.false_positives, 1501);
  EXPECT_EQ(r.pointwise.false_negatives, 2000);
  EXPECT_EQ(r.pointwise.true_negatives, 60000 - 10001 - 1501);
  EXPECT_DOUBLE_EQ(r.pointwise.F1(), 16002.0 / 19503.0);
  EXPECT_DOUBLE_EQ(r.pointwise.FalseAlarmRatePercent(), 100.0 * 1501 / 49999);
  EXPECT_DOUBLE_EQ(r.pointwise.MissedAlarmRatePercent(), 100.0 * 2000 / 10001);

  // NAB: windows [10, 15] and [20, 25]; 12 s is at p = 0.4 of the first, 40 s is a false
  // positive, the fault's end is missed. tsad's curve at p = 0.4 is 0.6284005289619247 (Standard)
  // and 0.5915753561563496 (LowFP).
  EXPECT_EQ(r.nab.windows, 2);
  EXPECT_EQ(r.nab.true_positives, 1);
  EXPECT_EQ(r.nab.false_negatives, 1);
  EXPECT_EQ(r.nab.false_positives, 1);
  ASSERT_EQ(r.nab.profiles.size(), 3u);
  EXPECT_NEAR(r.nab.profiles[0].Normalized(), 100.0 * (0.6284005289619247 - 1 - 0.11 + 2) / 4, 1e-9);
  EXPECT_NEAR(r.nab.profiles[1].Normalized(), 100.0 * (0.5915753561563496 - 1 - 0.22 + 2) / 4, 1e-9);
  EXPECT_NEAR(r.nab.profiles[2].Normalized(), 100.0 * (0.6284005289619247 - 2 - 0.11 + 4) / 6, 1e-9);
}

TEST(EpisodeScorerTest, WithoutLabelsEveryScoredEpisodeIsAFalseAlarm) {
  const RunScore r = MustScore(MakeScorer(), {}, Times1kHz(0, 10), {{1 * kS, 2 * kS}, {5 * kS, 5 * kS}});
  EXPECT_TRUE(r.faults.empty());
  EXPECT_EQ(r.false_alarms, 2);
  EXPECT_EQ(r.fault_free_ns, 9999 * kMs);
  EXPECT_NEAR(r.FalseAlarmsPerHour(), 2 * 3600.0 / 9.999, 1e-9);
  EXPECT_TRUE(std::isnan(r.MeanDelaySeconds()));
  EXPECT_EQ(r.pointwise.true_positives, 0);
  EXPECT_EQ(r.pointwise.false_negatives, 0);
  EXPECT_EQ(r.pointwise.false_positives, 1001 + 1);
  EXPECT_EQ(r.pointwise.true_negatives, 10000 - 1002);
  EXPECT_EQ(r.nab.windows, 0);
  EXPECT_EQ(r.nab.false_positives, 2);
  EXPECT_TRUE(std::isnan(r.nab.profiles[0].Normalized()));
}

TEST(EpisodeScorerTest, WithoutEpisodesEveryFaultIsMissedAndNabIsZero) {
  const RunScore r = MustScore(MakeScorer(), {Fault(2 * kS, 3 * kS), Fault(100 * kS, 110 * kS)},
                               Times1kHz(0, 200), {});
  ASSERT_EQ(r.faults.size(), 2u);
  EXPECT_FALSE(r.faults[0].detected);
  EXPECT_FALSE(r.faults[1].detected);
  EXPECT_EQ(r.faults[1].label_index, 1);
  EXPECT_EQ(r.FaultsDetected(), 0);
  EXPECT_EQ(r.false_alarms, 0);
  EXPECT_EQ(r.FalseAlarmsPerHour(), 0.0);
  EXPECT_EQ(r.pointwise.true_positives, 0);
  EXPECT_EQ(r.pointwise.false_positives, 0);
  EXPECT_EQ(r.pointwise.false_negatives, 1001 + 10001);
  EXPECT_EQ(r.nab.windows, 4);
  for (const NabProfileScore& p : r.nab.profiles) EXPECT_NEAR(p.Normalized(), 0.0, 1e-12) << p.profile;
}

TEST(EpisodeScorerTest, EpisodeOpenAtFaultStartDetectsItWithZeroDelayButIsStillAFalseAlarm) {
  const RunScore r = MustScore(MakeScorer(), {Fault(10 * kS, 20 * kS)}, Times1kHz(0, 30), {{8 * kS, 12 * kS}});
  ASSERT_EQ(r.faults.size(), 1u);
  EXPECT_TRUE(r.faults[0].detected);
  EXPECT_TRUE(r.faults[0].detected_by_open_episode);
  EXPECT_EQ(r.faults[0].delay_ns, 0);
  EXPECT_EQ(r.faults[0].alarms_in_window, 0);
  EXPECT_EQ(r.false_alarms, 1);
  // Samples 8.000..9.999 s are false positives, 10.000..12.000 s true positives.
  EXPECT_EQ(r.pointwise.false_positives, 2000);
  EXPECT_EQ(r.pointwise.true_positives, 2001);
}

TEST(EpisodeScorerTest, EpisodeStartingExactlyAtFaultStartIsNotAnOpenEpisode) {
  const RunScore r = MustScore(MakeScorer(), {Fault(10 * kS, 20 * kS)}, Times1kHz(0, 30),
                               {{8 * kS, 12 * kS}, {10 * kS, 11 * kS}});
  EXPECT_TRUE(r.faults[0].detected);
  EXPECT_FALSE(r.faults[0].detected_by_open_episode);
  EXPECT_EQ(r.faults[0].delay_ns, 0);
  EXPECT_EQ(r.faults[0].alarms_in_window, 1);
}

TEST(EpisodeScorerTest, EpisodeWithinGraceAfterTheFaultsEndDetectsIt) {
  const Labels labels = {Fault(10 * kS, 20 * kS)};
  const RunScore in_grace = MustScore(MakeScorer(), labels, Times1kHz(0, 30), {{20500 * kMs, 22 * kS}});
  EXPECT_TRUE(in_grace.faults[0].detected);
  EXPECT_EQ(in_grace.faults[0].delay_ns, 10500 * kMs);
  EXPECT_EQ(in_grace.false_alarms, 0);
  const RunScore at_grace_end = MustScore(MakeScorer(), labels, Times1kHz(0, 30), {{21 * kS, 22 * kS}});
  EXPECT_TRUE(at_grace_end.faults[0].detected);
  const RunScore after = MustScore(MakeScorer(), labels, Times1kHz(0, 30), {{21 * kS + 1, 22 * kS}});
  EXPECT_FALSE(after.faults[0].detected);
  EXPECT_EQ(after.false_alarms, 1);
  const RunScore no_grace =
      MustScore(MakeScorer({.detection_grace_ns = 0}), labels, Times1kHz(0, 30), {{20500 * kMs, 22 * kS}});
  EXPECT_FALSE(no_grace.faults[0].detected);
  EXPECT_EQ(no_grace.false_alarms, 1);
}

TEST(EpisodeScorerTest, EpisodeInsideACommandedTransientIsCountedApartAndItsSamplesAreNotScored) {
  const RunScore r = MustScore(MakeScorer(), {Fault(10 * kS, 20 * kS), Transient(30 * kS, 35 * kS)},
                               Times1kHz(0, 60), {{31 * kS, 36 * kS}});
  EXPECT_THAT(r.episode_classes, ElementsAre(EpisodeClass::kCommandedTransient));
  EXPECT_EQ(r.transient_alarms, 1);
  EXPECT_EQ(r.false_alarms, 0);
  EXPECT_EQ(r.nab.false_positives, 0);  // not a NAB detection either
  // 5001 transient samples are not scored; 35.001..36.000 s are false positives.
  EXPECT_EQ(r.pointwise.total(), 60000 - 5001);
  EXPECT_EQ(r.pointwise.false_positives, 1000);
  // Fault-free time: 59.999 s minus [10, 21] and [30, 35].
  EXPECT_EQ(r.fault_free_ns, 59999 * kMs - 11 * kS - 5 * kS);
}

TEST(EpisodeScorerTest, FaultWindowTakesPrecedenceOverATransient) {
  const RunScore r = MustScore(MakeScorer(), {Fault(10 * kS, 20 * kS), Transient(15 * kS, 25 * kS)},
                               Times1kHz(0, 30), {{16 * kS, 17 * kS}, {22 * kS, 23 * kS}});
  EXPECT_THAT(r.episode_classes, ElementsAre(EpisodeClass::kFaultWindow, EpisodeClass::kCommandedTransient));
  EXPECT_EQ(r.faults[0].delay_ns, 6 * kS);
  // Overlapping fault window [10, 21] and transient [15, 25] leave [0, 10] and [25, 29.999].
  EXPECT_EQ(r.fault_free_ns, 10 * kS + 4999 * kMs);
}

TEST(EpisodeScorerTest, ScoredFromCutsAnEpisodeAndDropsEarlierFaults) {
  const EpisodeScorer scorer = MakeScorer({.scored_from_ns = 5 * kS});
  const RunScore r = MustScore(scorer, {Fault(1 * kS, 2 * kS), Fault(4 * kS, 8 * kS), Fault(20 * kS, 22 * kS)},
                               Times1kHz(0, 30), {{3 * kS, 7 * kS}, {25 * kS, 26 * kS}});
  EXPECT_THAT(r.episode_classes, ElementsAre(EpisodeClass::kNotScored, EpisodeClass::kFalseAlarm));
  EXPECT_EQ(r.episodes_not_scored, 1);
  EXPECT_EQ(r.false_alarms, 1);
  EXPECT_EQ(r.faults_not_scored, 2);
  ASSERT_EQ(r.faults.size(), 1u);
  EXPECT_EQ(r.faults[0].label_index, 2);
  EXPECT_FALSE(r.faults[0].detected);
  // Samples from 5 s on: 25000. Episode 1 covers 5.000..7.000 s inside fault 2 (TP 2001);
  // fault 2 continues to 8.000 s (FN 1000); fault 3: FN 2001; episode 2: FP 1001.
  EXPECT_EQ(r.pointwise.total(), 25000);
  EXPECT_EQ(r.pointwise.true_positives, 2001);
  EXPECT_EQ(r.pointwise.false_negatives, 1000 + 2001);
  EXPECT_EQ(r.pointwise.false_positives, 1001);
  // Scored span [5, 29.999] s minus fault windows [5, 9] and [20, 23].
  EXPECT_EQ(r.scored_ns, 24999 * kMs);
  EXPECT_EQ(r.fault_free_ns, 24999 * kMs - 4 * kS - 3 * kS);
  // Changepoints at or after 5 s: 8, 20, 22 s.
  EXPECT_EQ(r.nab.windows, 3);
}

TEST(EpisodeScorerTest, OnlyScoredEpisodesCanDetectAFaultAsOpenEpisodes) {
  const EpisodeScorer scorer = MakeScorer({.scored_from_ns = 5 * kS});
  const RunScore r = MustScore(scorer, {Fault(6 * kS, 8 * kS)}, Times1kHz(0, 10), {{3 * kS, 7 * kS}});
  EXPECT_FALSE(r.faults[0].detected);
}

TEST(EpisodeScorerTest, RejectsInvalidOptionsNamingTheField) {
  absl::StatusOr<EpisodeScorer> s = EpisodeScorer::Create({.detection_grace_ns = -1});
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.status().message(), HasSubstr("detection_grace_ns: must be >= 0, got -1"));
  s = EpisodeScorer::Create({.nab_window_ns = 0});
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.status().message(), HasSubstr("nab_window_ns: must be > 0, got 0"));
  s = EpisodeScorer::Create({.nab_profiles = {{"x", 1.0, -0.1, 0.0}}});
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.status().message(), HasSubstr("nab_profiles[0].a_fn"));
  s = EpisodeScorer::Create({.nab_score_function = static_cast<NabScoreFunction>(7)});
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.status().message(), HasSubstr("nab_score_function"));
}

TEST(EpisodeScorerTest, RejectsInvalidInputsNamingTheElement) {
  const EpisodeScorer scorer = MakeScorer();
  absl::StatusOr<RunScore> r = scorer.Score({}, {0, 5, 5}, {});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("sample_times_ns[2]: must be > the previous time 5, got 5"));
  r = scorer.Score({Fault(0, 1), Fault(9, 8)}, {0, 1}, {});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("labels[1].end_ns: must be >= start_ns 9, got 8"));
  r = scorer.Score({}, {0, 1}, {{4, 3}});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("episodes[0].end_ns: must be >= start_ns 4, got 3"));
  r = scorer.Score({{0, 1, static_cast<LabelKind>(9), "?"}}, {0, 1}, {});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("labels[0].kind"));
}

TEST(EpisodeScorerTest, EmptyRecordingHasNoScoredTime) {
  const RunScore r = MustScore(MakeScorer(), {Fault(1 * kS, 2 * kS)}, {}, {{1 * kS, 1 * kS}});
  EXPECT_EQ(r.scored_ns, 0);
  EXPECT_EQ(r.fault_free_ns, 0);
  EXPECT_TRUE(std::isnan(r.FalseAlarmsPerHour()));
  EXPECT_EQ(r.pointwise.total(), 0);
  EXPECT_TRUE(r.faults[0].detected);
}

// Randomised runs against a brute-force reference: every sample checked against every interval,
// fault-free time counted millisecond by millisecond, delays by scanning every episode.
class EpisodeScorerReferenceTest : public testing::TestWithParam<int> {};

TEST_P(EpisodeScorerReferenceTest, MatchesBruteForceReference) {
  std::mt19937_64 rng(GetParam());
  auto uniform = [&rng](int64_t lo, int64_t hi) { return std::uniform_int_distribution<int64_t>(lo, hi)(rng); };
  // Times on a millisecond grid with gaps of 1-3 ms, over about 20 s.
  std::vector<int64_t> times;
  for (int64_t ms = uniform(0, 50); ms < 20000; ms += uniform(1, 3)) times.push_back(ms * kMs);
  Labels labels;
  for (int i = uniform(0, 3); i > 0; --i) {
    const int64_t a = uniform(0, 19000);
    labels.push_back(Fault(a * kMs, (a + uniform(0, 3000)) * kMs));
  }
  for (int i = uniform(0, 2); i > 0; --i) {
    const int64_t a = uniform(0, 19000);
    labels.push_back(Transient(a * kMs, (a + uniform(0, 2000)) * kMs));
  }
  std::vector<Episode> episodes;
  for (int i = uniform(0, 8); i > 0; --i) {
    const int64_t a = uniform(0, 19900);
    episodes.push_back({a * kMs, (a + uniform(0, 1500)) * kMs});
  }
  const int64_t grace_ms = uniform(0, 1000);
  const int64_t scored_from_ms = uniform(0, 1) == 0 ? -1 : uniform(0, 5000);
  const EpisodeScorer scorer =
      MakeScorer({.scored_from_ns = scored_from_ms * kMs, .detection_grace_ns = grace_ms * kMs});
  const RunScore r = MustScore(scorer, labels, times, episodes);

  auto in_kind = [&labels](int64_t t, LabelKind kind, int64_t extend) {
    for (const LabelInterval& l : labels) {
      if (l.kind == kind && l.start_ns <= t && t <= l.end_ns + extend) return true;
    }
    return false;
  };
  const int64_t scored_from = scored_from_ms * kMs;
  const int64_t grace = grace_ms * kMs;

  PointwiseCounts expected;
  for (int64_t t : times) {
    if (t < scored_from || in_kind(t, LabelKind::kCommandedTransient, 0)) continue;
    bool predicted = false;
    for (const Episode& e : episodes) predicted = predicted || (e.start_ns <= t && t <= e.end_ns);
    const bool actual = in_kind(t, LabelKind::kFault, 0);
    (predicted ? (actual ? expected.true_positives : expected.false_positives)
               : (actual ? expected.false_negatives : expected.true_negatives))++;
  }
  EXPECT_EQ(r.pointwise, expected);

  int64_t false_alarms = 0;
  int64_t transient_alarms = 0;
  for (const Episode& e : episodes) {
    if (e.start_ns < scored_from || in_kind(e.start_ns, LabelKind::kFault, grace)) continue;
    (in_kind(e.start_ns, LabelKind::kCommandedTransient, 0) ? transient_alarms : false_alarms)++;
  }
  EXPECT_EQ(r.false_alarms, false_alarms);
  EXPECT_EQ(r.transient_alarms, transient_alarms);

  // Fault-free time: each millisecond cell [k, k+1] of the scored span not inside an excluded
  // interval (all endpoints are on the millisecond grid).
  int64_t free_ms = 0;
  if (!times.empty()) {
    for (int64_t k = std::max(scored_from, times.front()) / kMs; k < times.back() / kMs; ++k) {
      bool covered = false;
      for (const LabelInterval& l : labels) {
        const int64_t end = l.end_ns + (l.kind == LabelKind::kFault ? grace : 0);
        covered = covered || (l.start_ns <= k * kMs && (k + 1) * kMs <= end);
      }
      free_ms += covered ? 0 : 1;
    }
  }
  EXPECT_EQ(r.fault_free_ns, free_ms * kMs);

  size_t f = 0;
  for (size_t i = 0; i < labels.size(); ++i) {
    const LabelInterval& l = labels[i];
    if (l.kind != LabelKind::kFault || l.start_ns < scored_from) continue;
    ASSERT_LT(f, r.faults.size());
    const FaultResult& got = r.faults[f++];
    EXPECT_EQ(got.label_index, static_cast<int>(i));
    int64_t best = std::numeric_limits<int64_t>::max();
    for (const Episode& e : episodes) {
      if (e.start_ns < scored_from) continue;
      if (e.start_ns <= l.start_ns && l.start_ns <= e.end_ns) best = 0;
      if (l.start_ns <= e.start_ns && e.start_ns <= l.end_ns + grace) best = std::min(best, e.start_ns - l.start_ns);
    }
    EXPECT_EQ(got.detected, best != std::numeric_limits<int64_t>::max());
    if (got.detected) {
      EXPECT_EQ(got.delay_ns, best);
    }
  }
  EXPECT_EQ(f, r.faults.size());
}

// Sample times 0, 1, ..., n - 1 seconds: SKAB's rate, small enough to count edges by hand.
std::vector<int64_t> Times1Hz(int64_t n) {
  std::vector<int64_t> t;
  for (int64_t i = 0; i < n; ++i) t.push_back(i * kS);
  return t;
}

double StandardNab(const NabResult& nab) { return nab.profiles.at(0).Normalized(); }

// Fault 20-40 s at 1 Hz for 100 s, NAB windows of 10 s: [20, 30] and [40, 50]. Episodes 22-39 s
// and 70-70 s. By starts the detections are 22 and 70; by edges (y changes) 22, 40 (the first
// unflagged sample after 39), 70 and 71.
//   A(0.2), Standard: k = 200, x = -pi/2 + 200 pi/999, A = 1.11/2 (1 - tanh x / tanh(pi/2)) - 0.11
//                     = 0.890421266296 (evaluated apart with Python's math module).
//   starts: raw = A(0.2) + A_FN + A_FP = 0.8904 - 1 - 0.11; null -2, perfect 2:
//           100 (raw + 2) / 4 = 44.5105.
//   edges:  raw = A(0.2) + A(0) + 2 A_FP = 0.8904 + 1 - 0.22: 100 (raw + 2) / 4 = 91.7605.
TEST(EpisodeScorerTest, NabByEdgesCountsTheFallingEdgeAsADetectionOfTheFaultEnd) {
  const EpisodeScorer scorer = MakeScorer({.detection_grace_ns = 0, .nab_window_ns = 10 * kS});
  const RunScore r = MustScore(scorer, {Fault(20 * kS, 40 * kS)}, Times1Hz(100), {{22 * kS, 39 * kS}, {70 * kS, 70 * kS}});
  EXPECT_EQ(r.nab.windows, 2);
  EXPECT_EQ(r.nab.true_positives, 1);
  EXPECT_EQ(r.nab.false_negatives, 1);
  EXPECT_EQ(r.nab.false_positives, 1);
  EXPECT_NEAR(StandardNab(r.nab), 44.510531657410894, 1e-9);

  EXPECT_EQ(r.nab_edges.windows, 2);
  EXPECT_EQ(r.nab_edges.true_positives, 2);
  EXPECT_EQ(r.nab_edges.false_negatives, 0);
  EXPECT_EQ(r.nab_edges.false_positives, 2);
  EXPECT_EQ(r.nab_edges.ignored_detections, 0);
  EXPECT_NEAR(StandardNab(r.nab_edges), 91.7605316574109, 1e-9);
  // LowFP (A_FP = -0.22): starts 100 (A'(0.2) - 1 - 0.22 + 2) / 4, edges 100 (A'(0.2) + 1 - 0.44 + 2) / 4,
  // A'(0.2) = 1.22/2 (1 - tanh x / tanh(pi/2)) - 0.22 = 0.879562.
  ASSERT_EQ(r.nab_edges.profiles.at(1).profile, "low_fp");
  EXPECT_NEAR(r.nab.profiles.at(1).Normalized(), 41.48905281264981, 1e-9);
  EXPECT_NEAR(r.nab_edges.profiles.at(1).Normalized(), 85.98905281264982, 1e-9);
}

TEST(EpisodeScorerTest, NabByEdgesLeavesOutEdgesInsideACommandedTransient) {
  // The episode 60-64 s lies in the stop 58-70 s: its edges at 60 and 65 are not detections,
  // as its start is not one. The fault's episode 21-23 s gives 21 (window [20, 30]) and 24
  // (ignored: second in that window); the end changepoint 25 opens [30, 40] (trimmed), missed.
  const EpisodeScorer scorer = MakeScorer({.detection_grace_ns = 0, .nab_window_ns = 10 * kS});
  const RunScore r = MustScore(scorer, {Fault(20 * kS, 25 * kS), Transient(58 * kS, 70 * kS)}, Times1Hz(100),
                               {{21 * kS, 23 * kS}, {60 * kS, 64 * kS}});
  EXPECT_EQ(r.transient_alarms, 1);
  EXPECT_EQ(r.nab.false_positives, 0);
  EXPECT_EQ(r.nab_edges.false_positives, 0);
  EXPECT_EQ(r.nab_edges.true_positives, 1);
  EXPECT_EQ(r.nab_edges.ignored_detections, 1);
  EXPECT_EQ(r.nab_edges.false_negatives, 1);
}

TEST(EpisodeScorerTest, NabByEdgesIgnoresTheUnscoredPartOfTheSeries) {
  // scored_from 10 s: the series starts at sample 10, already 1 (episode 5-12 s), so the first
  // edge is the fall at 13 s; the episode is not scored as an event, so by starts NAB sees none.
  const EpisodeScorer scorer = MakeScorer({.scored_from_ns = 10 * kS, .nab_window_ns = 5 * kS});
  const RunScore r = MustScore(scorer, {Fault(12 * kS, 12 * kS)}, Times1Hz(30), {{5 * kS, 12 * kS}});
  EXPECT_EQ(r.episodes_not_scored, 1);
  EXPECT_EQ(r.nab.windows, 1);  // 12 s, once: start and end are the same instant
  EXPECT_EQ(r.nab.true_positives, 0);
  EXPECT_EQ(r.nab_edges.true_positives, 1);  // 13 s at p = 0.2 of [12, 17]
  EXPECT_EQ(r.nab_edges.false_positives, 0);
}

LabelInterval Nuisance(int64_t start_ns, int64_t end_ns) {
  return {start_ns, end_ns, LabelKind::kNuisance, "noise burst"};
}

// Fault 10-20 s (grace 1 s), noise burst 30-31 s, stop 50-55 s, 1 kHz for 60 s. Episodes: 12 s
// (detects), 30.5 s (in the burst), 40 s (plain false alarm), 52 s (in the stop), 20.5 s (in the
// grace: a fault-window alarm even though the burst rule would not apply anyway).
TEST(EpisodeScorerTest, AlarmsInANuisanceAreFalseAlarmsCountedApartAndItsTimeIsFaultFree) {
  const EpisodeScorer scorer = MakeScorer({.nab_window_ns = 5 * kS});
  const std::vector<Episode> episodes = {{12 * kS, 13 * kS},
                                         {30500 * kMs, 30700 * kMs},
                                         {40 * kS, 40 * kS},
                                         {52 * kS, 53 * kS},
                                         {20500 * kMs, 20500 * kMs}};
  const RunScore r = MustScore(scorer, {Fault(10 * kS, 20 * kS), Nuisance(30 * kS, 31 * kS), Transient(50 * kS, 55 * kS)},
                               Times1kHz(0, 60), episodes);
  EXPECT_THAT(r.episode_classes, ElementsAre(EpisodeClass::kFaultWindow, EpisodeClass::kFalseAlarm,
                                             EpisodeClass::kFalseAlarm, EpisodeClass::kCommandedTransient,
                                             EpisodeClass::kFaultWindow));
  EXPECT_EQ(r.false_alarms, 2);     // 30.5 s and 40 s
  EXPECT_EQ(r.nuisance_alarms, 1);  // 30.5 s
  EXPECT_EQ(r.transient_alarms, 1);
  EXPECT_EQ(r.fault_window_alarms, 2);
  // Scored span 0-59.999 s minus the fault window 10-21 s and the stop 50-55 s; the burst stays.
  EXPECT_EQ(r.fault_free_ns, 59'999 * kMs - 11 * kS - 5 * kS);
  EXPECT_EQ(r.nuisance_ns, 1 * kS);
  // Point-wise, the burst's samples are normal ones: the 30.5-30.7 s episode's 201 samples are
  // false positives, like the 40 s one's single sample. Fault 10-20 s: 10001 samples, of which
  // 12-13 s (1001) are flagged; 13.001-20 s missed. 20.5 s is after the fault: one more FP.
  EXPECT_EQ(r.pointwise.true_positives, 1001);
  EXPECT_EQ(r.pointwise.false_positives, 201 + 1 + 1);
  EXPECT_EQ(r.pointwise.false_negatives, 10001 - 1001);
  // 60000 samples, 5001 of them in the stop (50-55 s inclusive) are not scored.
  EXPECT_EQ(r.pointwise.total(), 60000 - 5001);
  // The burst's edges are not changepoints: windows only at 10 s and 20 s.
  EXPECT_EQ(r.nab.windows, 2);
  EXPECT_EQ(r.nab.false_positives, 2);  // 30.5 s and 40 s
}

TEST(EpisodeScorerTest, ChangepointLabelsReplaceTheLabelsAsNabChangepointsOnly) {
  // SKAB's way: the anomaly 10-20 s is the point-wise truth; the changepoint column marks 11 s
  // and 21 s, written as zero-length fault labels. Episode 11-19 s.
  const EpisodeScorer scorer = MakeScorer({.nab_window_ns = 5 * kS});
  const Labels changepoints = {Fault(11 * kS, 11 * kS), Fault(21 * kS, 21 * kS)};
  const RunScore r =
      MustScore(scorer, {Fault(10 * kS, 20 * kS)}, Times1Hz(40), {{11 * kS, 19 * kS}});
  absl::StatusOr<RunScore> by_cp = scorer.Score({Fault(10 * kS, 20 * kS)}, Times1Hz(40), {{11 * kS, 19 * kS}}, &changepoints);
  ASSERT_TRUE(by_cp.ok()) << by_cp.status();
  // Same faults, delays and point-wise counts either way.
  EXPECT_EQ(by_cp->faults.size(), 1u);
  EXPECT_EQ(by_cp->faults[0].delay_ns, 1 * kS);
  EXPECT_EQ(by_cp->pointwise, r.pointwise);
  // NAB: the labels give windows [10, 15] and [20, 25]; the changepoints [11, 16] and [21, 26].
  // Starts: 11 s is p = 0.2 of [10, 15] but p = 0 of [11, 16] (A = A_TP exactly).
  EXPECT_EQ(r.nab.windows, 2);
  EXPECT_EQ(by_cp->nab.windows, 2);
  EXPECT_EQ(by_cp->nab.true_positives, 1);
  EXPECT_DOUBLE_EQ(by_cp->nab.profiles[0].raw, 1.0 - 1.0);
  // Edges: 11 s and 20 s (fall after 19 s): 20 s is outside [11, 16] and before [21, 26]: a
  // false positive against the changepoints, a detection at p = 0 of [20, 25] against the labels.
  EXPECT_EQ(by_cp->nab_edges.false_positives, 1);
  EXPECT_EQ(r.nab_edges.true_positives, 2);
  EXPECT_EQ(r.nab_edges.false_positives, 0);

  const Labels bad = {Fault(5 * kS, 4 * kS)};
  by_cp = scorer.Score({}, Times1Hz(10), {}, &bad);
  EXPECT_EQ(by_cp.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(by_cp.status().message()),
            "changepoint_labels[0].end_ns: must be >= start_ns 5000000000, got 4000000000");
}

INSTANTIATE_TEST_SUITE_P(Seeds, EpisodeScorerReferenceTest, testing::Range(1, 41));

}  // namespace
}  // namespace hotfire::eval
