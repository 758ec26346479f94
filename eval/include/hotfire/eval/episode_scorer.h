// Scores one detector's alarm episodes on one run against the run's labelled intervals.
//
// Inputs: the labels (faults, commanded transients and nuisances, [start_ns, end_ns] inclusive), the
// recording's sample times (strictly increasing) and the detector's episodes (any order, may
// overlap: direction does not matter). All times are int64 nanoseconds on the recording's clock;
// durations in reports are nanoseconds unless a name ends in _s / Seconds / PerHour.
//
// Definitions (docs/evaluation.md says the same with examples):
//  * Scored. A sample, episode or changepoint is scored when its time (an episode's: its start)
//    is >= scored_from_ns; nothing earlier is counted anywhere (SKAB's first 400 rows are
//    training data). An episode that starts before scored_from_ns is "not scored" as an event,
//    but its samples from scored_from_ns on still count point-wise. A fault is scored when its
//    start is >= scored_from_ns (a fault already under way is not in the per-fault list, though
//    its later samples and its end changepoint are scored).
//    The scored span is [max(scored_from_ns, first sample), last sample].
//  * Fault window of a fault label: [start_ns, end_ns + detection_grace_ns].
//  * Each scored episode is classified by its start time, first rule that applies:
//      kFaultWindow        inside the fault window of any fault label (scored or not);
//      kCommandedTransient inside a commanded transient [start_ns, end_ns];
//      kFalseAlarm         anywhere else. Those that start inside a nuisance interval (a label
//                          of kind kNuisance: not a fault, e.g. a sensor-noise burst) are also
//                          counted in nuisance_alarms, a part of false_alarms.
//  * Detection of a scored fault. Candidates are the scored episodes that start inside its fault
//    window (delay = episode start - fault start) and those already open at the fault's start,
//    start < fault start <= end (delay 0: the alarm was up when the fault began; such an episode
//    is still a false alarm or transient alarm for where it started). The fault is detected when
//    there is a candidate; its delay is the smallest candidate delay. detected_by_open_episode
//    says that delay 0 came only from an open episode.
//  * Fault-free scored time: the length of the scored span minus the part of it covered by the
//    union of all fault windows (grace included: no false alarm can start there either) and
//    commanded transients. Nuisance intervals are fault-free time (nuisance_ns is their share).
//    False alarms per hour = false alarms / that time; NaN when it is 0.
//  * Point-wise (SKAB's outlier problem): a sample is scored when it is scored (above) and
//    outside every commanded transient. It is predicted anomalous when inside some episode
//    [start, end] (any episode, even one not scored as an event), actually anomalous when inside
//    some fault label [start, end] (no grace); nuisance samples are normal ones. See
//    pointwise_counts.h for the ratios.
//  * NAB (SKAB's changepoint problem, nab_score.h): the true changepoints are the start and the
//    end_ns of every fault label, those >= scored_from_ns, of `changepoint_labels` when given and
//    of `labels` otherwise. Two conventions for the detections, both reported:
//      nab        "starts": the start times of scored episodes not classified kCommandedTransient;
//      nab_edges  "edges", SKAB's leaderboard: the changes of the point-wise prediction series
//                 (prediction_edges.h), 0 -> 1 and 1 -> 0, leaving out those inside a commanded
//                 transient and outside every fault window.
//    The two share the windows; a detector whose episodes end inside a window (1 -> 0) scores a
//    true positive by edges where by starts it may not.
//
// EpisodeScorer is immutable after Create: thread-safe.
#ifndef HOTFIRE_EVAL_EPISODE_SCORER_H_
#define HOTFIRE_EVAL_EPISODE_SCORER_H_

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/eval/episode.h"
#include "hotfire/eval/nab_score.h"
#include "hotfire/eval/pointwise_counts.h"
#include "hotfire/labels.h"

namespace hotfire::eval {

inline constexpr int64_t kNanosPerSecond = 1'000'000'000;

struct ScoringOptions {
  int64_t scored_from_ns = std::numeric_limits<int64_t>::min();  // default: score everything
  int64_t detection_grace_ns = 1 * kNanosPerSecond;  // >= 0
  int64_t nab_window_ns = 60 * kNanosPerSecond;      // > 0; SKAB uses 60 s
  std::vector<NabProfile> nab_profiles = DefaultNabProfiles();
  NabScoreFunction nab_score_function = NabScoreFunction::kSkab;
};

enum class EpisodeClass : uint8_t {
  kNotScored = 0,           // starts before scored_from_ns
  kFaultWindow = 1,         // starts inside some fault window
  kCommandedTransient = 2,  // starts inside a commanded transient (and no fault window)
  kFalseAlarm = 3,          // starts anywhere else
};

std::string_view EpisodeClassName(EpisodeClass c);  // "not_scored", "fault_window", ...

struct FaultResult {
  int label_index = 0;  // index into the labels given to Score
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  std::string name;
  bool detected = false;
  bool detected_by_open_episode = false;
  int64_t delay_ns = 0;          // when detected: >= 0
  int64_t alarms_in_window = 0;  // scored episodes starting inside the fault window

  double DelaySeconds() const { return static_cast<double>(delay_ns) / kNanosPerSecond; }
};

struct RunScore {
  std::vector<FaultResult> faults;  // one per scored fault, in label order
  int64_t faults_not_scored = 0;    // fault labels starting before scored_from_ns

  std::vector<EpisodeClass> episode_classes;  // parallel to the episodes given
  int64_t episodes_not_scored = 0;
  int64_t fault_window_alarms = 0;
  int64_t transient_alarms = 0;
  int64_t false_alarms = 0;     // nuisance alarms included
  int64_t nuisance_alarms = 0;  // false alarms that start inside a nuisance interval

  int64_t scored_ns = 0;      // length of the scored span
  int64_t fault_free_ns = 0;  // fault-free scored time
  int64_t nuisance_ns = 0;    // the part of fault_free_ns inside nuisance intervals

  PointwiseCounts pointwise;
  NabResult nab;        // detections = episode starts
  NabResult nab_edges;  // detections = edges of the predicted series (SKAB's leaderboard)

  int64_t FaultsDetected() const;
  double FalseAlarmsPerHour() const;  // NaN when fault_free_ns == 0
  double MeanDelaySeconds() const;    // over detected faults; NaN when none
};

class EpisodeScorer {
 public:
  // InvalidArgumentError naming the field: detection_grace_ns < 0, nab_window_ns <= 0, a bad
  // NAB profile (ValidateNabProfiles), an unknown nab_score_function.
  static absl::StatusOr<EpisodeScorer> Create(ScoringOptions options);

  // InvalidArgumentError naming the element when sample times do not strictly increase, a label
  // or an episode ends before it starts, or a label's kind is unknown. `changepoint_labels`, when
  // not null, replaces `labels` as the source of NAB's changepoints only (its fault labels' starts
  // and ends): how SKAB's `changepoint` column is scored, written as zero-length fault labels
  // (scripts/skab_report.py). It must outlive the call only.
  absl::StatusOr<RunScore> Score(const Labels& labels, const std::vector<int64_t>& sample_times_ns,
                                 const std::vector<Episode>& episodes,
                                 const Labels* changepoint_labels = nullptr) const;

  const ScoringOptions& options() const { return options_; }

 private:
  explicit EpisodeScorer(ScoringOptions options) : options_(std::move(options)) {}
  ScoringOptions options_;
};

}  // namespace hotfire::eval

#endif  // HOTFIRE_EVAL_EPISODE_SCORER_H_
