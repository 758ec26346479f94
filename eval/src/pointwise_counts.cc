#include "hotfire/eval/pointwise_counts.h"

namespace hotfire::eval {
namespace {

// numerator / denominator, or `if_empty` when the denominator is 0 (see the header).
double Ratio(int64_t numerator, int64_t denominator, double if_empty) {
  if (denominator == 0) return if_empty;
  return static_cast<double>(numerator) / static_cast<double>(denominator);
}

}  // namespace

double PointwiseCounts::Precision() const {
  return Ratio(true_positives, true_positives + false_positives, 1.0);
}

double PointwiseCounts::Recall() const {
  return Ratio(true_positives, true_positives + false_negatives, 1.0);
}

double PointwiseCounts::F1() const {
  return Ratio(2 * true_positives, 2 * true_positives + false_positives + false_negatives, 1.0);
}

double PointwiseCounts::FalseAlarmRatePercent() const {
  return 100.0 * Ratio(false_positives, false_positives + true_negatives, 0.0);
}

double PointwiseCounts::MissedAlarmRatePercent() const {
  return 100.0 * Ratio(false_negatives, false_negatives + true_positives, 0.0);
}

PointwiseCounts& PointwiseCounts::operator+=(const PointwiseCounts& other) {
  true_positives += other.true_positives;
  false_positives += other.false_positives;
  true_negatives += other.true_negatives;
  false_negatives += other.false_negatives;
  return *this;
}

}  // namespace hotfire::eval
