// NisWindow: whether an extended Kalman filter is consistent, from its normalised innovation
// squared (NIS = innovation^2 / S, dimensionless) averaged over the latest samples.
//
// For a consistent filter with a scalar measurement the NIS is chi-square with 1 degree of
// freedom, and the mean of N independent NIS values is chi2(N) / N (Bar-Shalom, Li and
// Kirubarajan, "Estimation with Applications to Tracking and Navigation", 2001, section 5.4:
// the NIS test). A mean above the upper bound says the innovations are larger than the filter
// believes (a wrong model, e.g. a wrong b = a^2/V of Eq. 6: divergence); below the lower bound,
// that the filter's noise settings are too pessimistic.
//
// A bench model is never exact: on the recorded reference run the (correct) filter's windowed
// mean stays between 0.35 and 3.1 while it monitors, outside the strict 99.9 % bounds
// [0.86, 1.15] for N = 1000. So the bounds are widened by a tolerance factor (upper * tolerance,
// lower / tolerance); see docs/metrics.md for the figures.
//
// The window is fed per batch (sum and count of the batch's NIS), so it holds whole batches: the
// mean is over the newest batches that make at least `window_samples` samples (at most one batch
// more). Value type; not thread-safe.
#ifndef HOTFIRE_METRICS_NIS_WINDOW_H_
#define HOTFIRE_METRICS_NIS_WINDOW_H_

#include <cstdint>
#include <deque>

namespace hotfire::metrics {

struct NisBounds {
  double lower = 0;  // of the mean of N chi2(1) values
  double upper = 0;
};

// The two-sided bounds with probability `probability` (in (0, 1)) of the mean of `samples` (>= 1)
// chi2(1) values: chi2_N((1-p)/2) / N and chi2_N((1+p)/2) / N, by the Wilson-Hilferty cube-root
// approximation (relative error below 1e-3 for N >= 100).
NisBounds ChiSquareMeanBounds(int64_t samples, double probability);

class NisWindow {
 public:
  enum class Verdict { kNotEnoughSamples, kWithin, kAbove, kBelow };

  // window_samples >= 1, probability in (0, 1), tolerance >= 1 (checked by the caller's flags).
  NisWindow(int64_t window_samples, double probability, double tolerance);

  // One batch's NIS: their sum and count (count 0 leaves the window as it is).
  void Add(double sum, int64_t count);

  int64_t samples() const { return count_; }
  double mean() const { return count_ > 0 ? sum_ / static_cast<double>(count_) : 0; }
  Verdict verdict() const;
  const NisBounds& bounds() const { return bounds_; }  // already widened by the tolerance

 private:
  struct Batch {
    double sum;
    int64_t count;
  };
  int64_t window_;
  NisBounds bounds_;
  std::deque<Batch> batches_;
  double sum_ = 0;
  int64_t count_ = 0;
};

}  // namespace hotfire::metrics

#endif  // HOTFIRE_METRICS_NIS_WINDOW_H_
