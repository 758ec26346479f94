#include "hotfire/eval/episode_scorer.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "hotfire/eval/prediction_edges.h"
#include "intervals.h"

namespace hotfire::eval {
namespace {

constexpr int64_t kMaxNs = std::numeric_limits<int64_t>::max();
constexpr double kNanosPerHour = 3600.0 * kNanosPerSecond;

int64_t SaturatingAdd(int64_t a, int64_t b) {  // b >= 0
  return a > kMaxNs - b ? kMaxNs : a + b;
}

using internal::AnyContains;
using internal::Interval;
using internal::IntervalCursor;
using internal::MergeIntervals;

bool IsKnownKind(LabelKind kind) {
  return kind == LabelKind::kFault || kind == LabelKind::kCommandedTransient || kind == LabelKind::kNuisance;
}

absl::Status ValidateLabels(const Labels& labels, const char* what) {
  for (size_t i = 0; i < labels.size(); ++i) {
    const LabelInterval& l = labels[i];
    if (l.end_ns < l.start_ns) {
      return absl::InvalidArgumentError(absl::StrFormat("%s[%d].end_ns: must be >= start_ns %d, got %d", what, i,
                                                        l.start_ns, l.end_ns));
    }
    if (!IsKnownKind(l.kind)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s[%d].kind: unknown value %d", what, i, static_cast<int>(l.kind)));
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateInputs(const Labels& labels, const std::vector<int64_t>& times,
                            const std::vector<Episode>& episodes, const Labels* changepoint_labels) {
  for (size_t i = 1; i < times.size(); ++i) {
    if (times[i] <= times[i - 1]) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "sample_times_ns[%d]: must be > the previous time %d, got %d", i, times[i - 1], times[i]));
    }
  }
  if (absl::Status s = ValidateLabels(labels, "labels"); !s.ok()) return s;
  if (changepoint_labels != nullptr) {
    if (absl::Status s = ValidateLabels(*changepoint_labels, "changepoint_labels"); !s.ok()) return s;
  }
  for (size_t i = 0; i < episodes.size(); ++i) {
    if (episodes[i].end_ns < episodes[i].start_ns) {
      return absl::InvalidArgumentError(absl::StrFormat("episodes[%d].end_ns: must be >= start_ns %d, got %d", i,
                                                        episodes[i].start_ns, episodes[i].end_ns));
    }
  }
  return absl::OkStatus();
}

// Length of the part of [span.start_ns, span.end_ns] that `merged` (sorted, disjoint) covers.
int64_t CoveredLength(const std::vector<Interval>& merged, const Interval& span) {
  int64_t covered = 0;
  for (const Interval& i : merged) {
    const int64_t lo = std::max(i.start_ns, span.start_ns);
    const int64_t hi = std::min(i.end_ns, span.end_ns);
    if (hi > lo) covered += hi - lo;
  }
  return covered;
}

}  // namespace

std::string_view EpisodeClassName(EpisodeClass c) {
  switch (c) {
    case EpisodeClass::kNotScored: return "not_scored";
    case EpisodeClass::kFaultWindow: return "fault_window";
    case EpisodeClass::kCommandedTransient: return "commanded_transient";
    case EpisodeClass::kFalseAlarm: return "false_alarm";
  }
  return "unknown";
}

int64_t RunScore::FaultsDetected() const {
  return std::count_if(faults.begin(), faults.end(), [](const FaultResult& f) { return f.detected; });
}

double RunScore::FalseAlarmsPerHour() const {
  if (fault_free_ns == 0) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(false_alarms) / (static_cast<double>(fault_free_ns) / kNanosPerHour);
}

double RunScore::MeanDelaySeconds() const {
  double sum = 0.0;
  int64_t n = 0;
  for (const FaultResult& f : faults) {
    if (!f.detected) continue;
    sum += f.DelaySeconds();
    ++n;
  }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : sum / static_cast<double>(n);
}

absl::StatusOr<EpisodeScorer> EpisodeScorer::Create(ScoringOptions options) {
  if (options.detection_grace_ns < 0) {
    return absl::InvalidArgumentError(
        absl::StrFormat("detection_grace_ns: must be >= 0, got %d", options.detection_grace_ns));
  }
  if (options.nab_window_ns <= 0) {
    return absl::InvalidArgumentError(absl::StrFormat("nab_window_ns: must be > 0, got %d", options.nab_window_ns));
  }
  if (absl::Status s = ValidateNabProfiles(options.nab_profiles); !s.ok()) return s;
  if (options.nab_score_function != NabScoreFunction::kSkab &&
      options.nab_score_function != NabScoreFunction::kNabSigmoid) {
    return absl::InvalidArgumentError(absl::StrFormat("nab_score_function: unknown value %d",
                                                      static_cast<int>(options.nab_score_function)));
  }
  return EpisodeScorer(std::move(options));
}

absl::StatusOr<RunScore> EpisodeScorer::Score(const Labels& labels, const std::vector<int64_t>& sample_times_ns,
                                              const std::vector<Episode>& episodes,
                                              const Labels* changepoint_labels) const {
  if (absl::Status s = ValidateInputs(labels, sample_times_ns, episodes, changepoint_labels); !s.ok()) return s;
  const int64_t scored_from = options_.scored_from_ns;

  std::vector<Interval> fault_labels;
  std::vector<Interval> fault_windows;
  std::vector<Interval> transients;
  std::vector<Interval> nuisances;
  for (const LabelInterval& l : labels) {
    switch (l.kind) {
      case LabelKind::kFault:
        fault_labels.push_back({l.start_ns, l.end_ns});
        fault_windows.push_back({l.start_ns, SaturatingAdd(l.end_ns, options_.detection_grace_ns)});
        break;
      case LabelKind::kCommandedTransient: transients.push_back({l.start_ns, l.end_ns}); break;
      case LabelKind::kNuisance: nuisances.push_back({l.start_ns, l.end_ns}); break;
    }
  }

  RunScore score;

  // Episodes as events, classified by their start.
  score.episode_classes.reserve(episodes.size());
  std::vector<int64_t> nab_detections;
  for (const Episode& e : episodes) {
    EpisodeClass c = EpisodeClass::kFalseAlarm;
    if (e.start_ns < scored_from) {
      c = EpisodeClass::kNotScored;
      ++score.episodes_not_scored;
    } else if (AnyContains(fault_windows, e.start_ns)) {
      c = EpisodeClass::kFaultWindow;
      ++score.fault_window_alarms;
    } else if (AnyContains(transients, e.start_ns)) {
      c = EpisodeClass::kCommandedTransient;
      ++score.transient_alarms;
    } else {
      ++score.false_alarms;
      // A nuisance is normal operation that looks abnormal: an alarm there is still false, and
      // counted apart so that "quiet on noise bursts" can be checked on its own.
      if (AnyContains(nuisances, e.start_ns)) ++score.nuisance_alarms;
    }
    score.episode_classes.push_back(c);
    if (c == EpisodeClass::kFaultWindow || c == EpisodeClass::kFalseAlarm) nab_detections.push_back(e.start_ns);
  }

  // NAB's true changepoints: both edges of every fault label, of `changepoint_labels` when given
  // (SKAB's changepoint column as zero-length fault labels, which differs from its anomaly edges).
  std::vector<int64_t> changepoints;
  for (const LabelInterval& l : changepoint_labels != nullptr ? *changepoint_labels : labels) {
    if (l.kind != LabelKind::kFault) continue;
    if (l.start_ns >= scored_from) changepoints.push_back(l.start_ns);
    if (l.end_ns >= scored_from) changepoints.push_back(l.end_ns);
  }

  // Per fault: detection and delay.
  for (size_t i = 0; i < labels.size(); ++i) {
    const LabelInterval& l = labels[i];
    if (l.kind != LabelKind::kFault) continue;
    if (l.start_ns < scored_from) {
      ++score.faults_not_scored;
      continue;
    }
    FaultResult f{.label_index = static_cast<int>(i), .start_ns = l.start_ns, .end_ns = l.end_ns, .name = l.name};
    const Interval window{l.start_ns, SaturatingAdd(l.end_ns, options_.detection_grace_ns)};
    bool open_at_start = false;
    int64_t best_in_window = kMaxNs;
    for (const Episode& e : episodes) {
      if (e.start_ns < scored_from) continue;
      if (window.Contains(e.start_ns)) {
        ++f.alarms_in_window;
        best_in_window = std::min(best_in_window, e.start_ns - l.start_ns);
      } else if (e.start_ns < l.start_ns && l.start_ns <= e.end_ns) {
        open_at_start = true;
      }
    }
    if (open_at_start) {
      f.detected = true;
      f.delay_ns = 0;
      f.detected_by_open_episode = best_in_window != 0;
    } else if (best_in_window != kMaxNs) {
      f.detected = true;
      f.delay_ns = best_in_window;
    }
    score.faults.push_back(std::move(f));
  }

  // Scored span and fault-free time.
  if (!sample_times_ns.empty()) {
    const Interval span{std::max(scored_from, sample_times_ns.front()), sample_times_ns.back()};
    if (span.end_ns > span.start_ns) {
      score.scored_ns = span.end_ns - span.start_ns;
      std::vector<Interval> excluded = fault_windows;
      excluded.insert(excluded.end(), transients.begin(), transients.end());
      const int64_t excluded_ns = CoveredLength(MergeIntervals(excluded), span);
      score.fault_free_ns = score.scored_ns - excluded_ns;
      // The nuisance time is the part of the fault-free time inside nuisance intervals.
      excluded.insert(excluded.end(), nuisances.begin(), nuisances.end());
      score.nuisance_ns = CoveredLength(MergeIntervals(std::move(excluded)), span) - excluded_ns;
    }
  }

  // Point-wise, one sweep over the samples.
  std::vector<Interval> episode_spans;
  episode_spans.reserve(episodes.size());
  for (const Episode& e : episodes) episode_spans.push_back({e.start_ns, e.end_ns});
  const std::vector<Interval> predicted = MergeIntervals(std::move(episode_spans));
  const std::vector<Interval> actual = MergeIntervals(fault_labels);
  const std::vector<Interval> excluded = MergeIntervals(transients);
  IntervalCursor in_predicted(predicted), in_actual(actual), in_excluded(excluded);
  for (int64_t t : sample_times_ns) {
    if (t < scored_from) continue;
    const bool p = in_predicted.Contains(t);
    const bool a = in_actual.Contains(t);
    if (in_excluded.Contains(t)) continue;
    PointwiseCounts& c = score.pointwise;
    if (p && a) ++c.true_positives;
    if (p && !a) ++c.false_positives;
    if (!p && !a) ++c.true_negatives;
    if (!p && a) ++c.false_negatives;
  }

  // NAB by SKAB's leaderboard convention: the predicted series' edges, leaving out those inside
  // a commanded transient outside every fault window, as the episode starts there are left out.
  std::vector<int64_t> edge_detections;
  for (int64_t t : PredictionEdgeTimes(sample_times_ns, episodes, scored_from)) {
    if (AnyContains(fault_windows, t) || !AnyContains(transients, t)) edge_detections.push_back(t);
  }

  const std::vector<NabWindow> windows = MakeNabWindows(std::move(changepoints), options_.nab_window_ns);
  score.nab = ScoreNab(windows, std::move(nab_detections), options_.nab_profiles, options_.nab_score_function);
  score.nab_edges =
      ScoreNab(windows, std::move(edge_detections), options_.nab_profiles, options_.nab_score_function);
  return score;
}

}  // namespace hotfire::eval
