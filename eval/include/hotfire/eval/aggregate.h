// Pooling the scores of one detector over several runs (files, seeds, grid points).
//
// Two views:
//  * AggregateSkab: SKAB's leaderboard way. Point-wise counts are summed over runs and the
//    ratios computed from the sums; NAB raw, null and perfect scores are summed per profile and
//    then normalised, 100 (sum raw - sum null) / (sum perfect - sum null), for both detection
//    conventions (episode starts and prediction edges, episode_scorer.h). For one run this is
//    that run's own result.
//  * SummarizeDetections: fault-level figures for grid studies. Probability of detection =
//    detected scored faults / scored faults (NaN with no fault); mean and max delay over all
//    detected faults of all runs pooled (not a mean of per-run means; NaN with none detected);
//    false alarms per hour = summed false alarms / summed fault-free scored time (NaN when 0);
//    nuisance alarms and nuisance time summed.
//
// Pure functions: thread-safe.
#ifndef HOTFIRE_EVAL_AGGREGATE_H_
#define HOTFIRE_EVAL_AGGREGATE_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/eval/episode_scorer.h"
#include "hotfire/eval/nab_score.h"
#include "hotfire/eval/pointwise_counts.h"

namespace hotfire::eval {

struct SkabAggregate {
  int64_t runs = 0;
  PointwiseCounts pointwise;  // summed
  NabResult nab;              // episode starts: counts and raw/null/perfect summed; Normalized() on the sums
  NabResult nab_edges;        // prediction edges, pooled the same way
};

// InvalidArgumentError when the runs were scored with different NAB profiles.
absl::StatusOr<SkabAggregate> AggregateSkab(const std::vector<RunScore>& runs);

struct DetectionSummary {
  int64_t runs = 0;
  int64_t faults = 0;           // scored faults
  int64_t faults_detected = 0;
  int64_t faults_detected_by_open_episode = 0;
  double probability_of_detection = 0.0;  // faults_detected / faults; NaN when faults == 0
  double mean_delay_s = 0.0;              // NaN when faults_detected == 0
  double max_delay_s = 0.0;               // NaN when faults_detected == 0
  int64_t false_alarms = 0;
  int64_t nuisance_alarms = 0;  // part of false_alarms
  int64_t transient_alarms = 0;
  int64_t fault_free_ns = 0;
  int64_t nuisance_ns = 0;      // part of fault_free_ns
  double false_alarms_per_hour = 0.0;     // NaN when fault_free_ns == 0
};

DetectionSummary SummarizeDetections(const std::vector<RunScore>& runs);

}  // namespace hotfire::eval

#endif  // HOTFIRE_EVAL_AGGREGATE_H_
