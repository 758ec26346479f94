// NAB score of detections against true changepoints: SKAB's "changepoint" problem.
//
// Follows the scoring of SKAB's leaderboard (waico/SKAB core/metrics.py, from the tsad library:
// chp_score with metric="nab", anomaly_window_destination="righter", the default
// intersection_mode "cut right window", clear_anomalies_mode=True, scale_func "improved",
// scale_koef 1), reimplemented here:
//
//  * Windows. Every distinct changepoint time c opens a window [c, c + window_ns] to its right.
//    Changepoints are sorted and duplicates dropped (a SKAB label series cannot mark one
//    timestamp twice). When a window reaches into the next one (end_i >= c_{i+1}), the next
//    window is trimmed to start where the previous one ends, and that shared boundary instant
//    belongs to the earlier window only (SKAB lets it count in both; here one detection scores at
//    most once).
//  * Detections are instants, chosen by the caller: episode start times, or the edges of the
//    predicted anomaly series as SKAB's leaderboard takes them (prediction_edges.h; both are
//    reported, see episode_scorer.h). In each window only the first detection
//    counts: it is a true positive scoring A(p) below, where p in [0, 1] is its relative position
//    in the (possibly trimmed) window. Later detections in the same window are ignored (neither
//    TP nor FP). A window without detection is a false negative scoring A_FN. A detection inside
//    no window is a false positive scoring A_FP, wherever it is.
//  * A(p), kSkab (tsad's "improved" function, discretised as tsad does on 1000 points):
//      k = min(floor(1000 p), 999), x = -pi/2 + k pi/999,
//      A(p) = (A_TP - A_FP)/2 * (1 - tanh(x)/tanh(pi/2)) + A_FP,
//    so A(0) = A_TP and A(1) = A_FP, decreasing in between.
//    kNabSigmoid (Lavin & Ahmad 2015): A(p) = A_TP * (2 / (1 + exp(5 y)) - 1) with y = p - 1, so
//    A(0) = 0.987 A_TP and A(1) = 0. (Original NAB also weights a false positive shortly after a
//    window by the sigmoid and centres windows on the anomaly; neither is done here.)
//  * Raw score = sum over TPs of A(p) + A_FN * #FN + A_FP * #FP. The null detector (no
//    detection) scores null = A_FN * #windows, the perfect one perfect = A_TP * #windows, and
//    normalised = 100 (raw - null) / (perfect - null): NaN when there is no window.
//    Several runs are pooled by summing raw, null and perfect before normalising (as SKAB does).
//
// Times are int64 nanoseconds. Pure functions of their arguments: thread-safe.
#ifndef HOTFIRE_EVAL_NAB_SCORE_H_
#define HOTFIRE_EVAL_NAB_SCORE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace hotfire::eval {

// NAB application profile: the weight of a true positive detected at the window's start, of a
// false positive and of a false negative.
struct NabProfile {
  std::string name;
  double a_tp = 1.0;
  double a_fp = -0.11;
  double a_fn = -1.0;
};

// SKAB's and NAB's three profiles: Standard (1, -0.11, -1), LowFP (1, -0.22, -1),
// LowFN (1, -0.11, -2).
std::vector<NabProfile> DefaultNabProfiles();

// OK when `profiles` is non-empty, names are non-empty and unique, every weight is finite,
// a_tp > 0, a_fp <= 0 and a_fn < 0. InvalidArgumentError naming the field otherwise, e.g.
// "nab_profiles[1].a_fn: must be < 0, got 1".
absl::Status ValidateNabProfiles(const std::vector<NabProfile>& profiles);

enum class NabScoreFunction {
  kSkab = 0,        // tsad's "improved" tanh scale, as SKAB's leaderboard
  kNabSigmoid = 1,  // the original NAB scaled sigmoid
};

// A scoring window. Contains t when start_ns <= t <= end_ns, or start_ns < t <= end_ns when
// start_open (a window trimmed by its predecessor).
struct NabWindow {
  int64_t changepoint_ns = 0;
  int64_t start_ns = 0;
  int64_t end_ns = 0;
  bool start_open = false;

  bool Contains(int64_t t_ns) const {
    return (start_open ? t_ns > start_ns : t_ns >= start_ns) && t_ns <= end_ns;
  }
  friend bool operator==(const NabWindow&, const NabWindow&) = default;
};

// Windows of `window_ns` (> 0) to the right of each distinct changepoint, trimmed as above.
// `changepoints_ns` may be unsorted and hold duplicates. End times saturate at INT64_MAX.
std::vector<NabWindow> MakeNabWindows(std::vector<int64_t> changepoints_ns, int64_t window_ns);

// A(p) of the header for a detection at relative position p in [0, 1] (clamped).
double NabTruePositiveScore(double relative_position, const NabProfile& profile,
                            NabScoreFunction function);

struct NabProfileScore {
  std::string profile;
  double raw = 0.0;
  double null_score = 0.0;     // A_FN * windows
  double perfect_score = 0.0;  // A_TP * windows

  // 100 (raw - null) / (perfect - null); NaN when perfect == null (no window).
  double Normalized() const;
};

struct NabResult {
  int64_t windows = 0;
  int64_t true_positives = 0;      // windows with a detection
  int64_t false_negatives = 0;     // windows without
  int64_t false_positives = 0;     // detections inside no window
  int64_t ignored_detections = 0;  // detections after the first in a window
  std::vector<NabProfileScore> profiles;  // in the order of the profiles given
};

// Scores `detections_ns` (any order) against `windows` (as made by MakeNabWindows) for every
// profile. Precondition: ValidateNabProfiles(profiles).ok().
NabResult ScoreNab(const std::vector<NabWindow>& windows, std::vector<int64_t> detections_ns,
                   const std::vector<NabProfile>& profiles, NabScoreFunction function);

// Pools `other` into `total` (counts and raw/null/perfect scores summed), as SKAB sums over its
// files. InvalidArgumentError when the two do not list the same profiles in the same order.
// A `total` without profiles (e.g. default-constructed) takes `other`'s.
absl::Status AccumulateNab(const NabResult& other, NabResult* total);

}  // namespace hotfire::eval

#endif  // HOTFIRE_EVAL_NAB_SCORE_H_
