// Point-wise confusion counts and the ratios SKAB reports for its "outlier" problem.
//
// Each scored sample is one trial: predicted anomalous when it lies inside an alarm episode,
// actually anomalous when it lies inside a fault label (see episode_scorer.h for which samples
// are scored). Counts are sample counts; rates are fractions or percentages as named.
//
// Ratios with a zero denominator take their ideal value ("nothing to get wrong"): precision 1
// when nothing was predicted, recall 1 when nothing was anomalous, F1 1 when TP + FP + FN = 0,
// FAR 0 % when no sample was normal, MAR 0 % when no sample was anomalous. F1 is computed from the
// counts as 2 TP / (2 TP + FP + FN), which is SKAB's TP / (TP + (FN + FP) / 2) and equals the
// harmonic mean of precision and recall whenever both are defined.
//
// Plain value type; thread-compatible.
#ifndef HOTFIRE_EVAL_POINTWISE_COUNTS_H_
#define HOTFIRE_EVAL_POINTWISE_COUNTS_H_

#include <cstdint>

namespace hotfire::eval {

struct PointwiseCounts {
  int64_t true_positives = 0;   // predicted anomalous, inside a fault
  int64_t false_positives = 0;  // predicted anomalous, outside every fault
  int64_t true_negatives = 0;   // not predicted, outside every fault
  int64_t false_negatives = 0;  // not predicted, inside a fault

  int64_t total() const { return true_positives + false_positives + true_negatives + false_negatives; }

  double Precision() const;           // TP / (TP + FP)
  double Recall() const;              // TP / (TP + FN)
  double F1() const;                  // 2 TP / (2 TP + FP + FN)
  double FalseAlarmRatePercent() const;   // FAR = 100 FP / (FP + TN)
  double MissedAlarmRatePercent() const;  // MAR = 100 FN / (FN + TP)

  // Sums counts: how SKAB pools its files before computing the ratios.
  PointwiseCounts& operator+=(const PointwiseCounts& other);
  friend bool operator==(const PointwiseCounts&, const PointwiseCounts&) = default;
};

}  // namespace hotfire::eval

#endif  // HOTFIRE_EVAL_POINTWISE_COUNTS_H_
