// The detections SKAB's leaderboard gives NAB: the edges of the predicted anomaly series.
//
// SKAB's notebooks score the changepoint problem by taking, from a method's point-wise
// prediction y (1 = anomalous), the rows where y changes: |y_i - y_{i-1}| = 1, both 0 -> 1 and
// 1 -> 0 (pandas' diff().abs(), the first row's NaN filled with 0). Hotfire's prediction series
// is the point-wise one of episode_scorer.h: y_i = 1 when sample i lies inside some episode
// [start_ns, end_ns]. So an episode contributes its first sample (0 -> 1) and the first sample
// after its last one (1 -> 0), unless it touches another episode or the end of the recording.
//
// Only scored samples (t >= scored_from_ns) form the series, as SKAB predicts only on the rows
// after its training part: the first scored sample has no predecessor and is never an edge.
//
// Times are int64 nanoseconds; sample times must strictly increase (the caller checks).
// Pure function: thread-safe.
#ifndef HOTFIRE_EVAL_PREDICTION_EDGES_H_
#define HOTFIRE_EVAL_PREDICTION_EDGES_H_

#include <cstdint>
#include <vector>

#include "hotfire/eval/episode.h"

namespace hotfire::eval {

// Times of the samples where the predicted series changes, in increasing order. O(n + m log m)
// for n samples and m episodes.
std::vector<int64_t> PredictionEdgeTimes(const std::vector<int64_t>& sample_times_ns,
                                         const std::vector<Episode>& episodes, int64_t scored_from_ns);

}  // namespace hotfire::eval

#endif  // HOTFIRE_EVAL_PREDICTION_EDGES_H_
