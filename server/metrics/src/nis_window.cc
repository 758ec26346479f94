#include "hotfire/metrics/nis_window.h"

#include <cmath>

namespace hotfire::metrics {
namespace {

// The standard normal quantile z with Phi(z) = p, by bisection on erfc (called once per window
// configuration, so speed does not matter and no approximation constants are needed).
double NormalQuantile(double p) {
  double lo = -40, hi = 40;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    const double phi = 0.5 * std::erfc(-mid / std::sqrt(2.0));
    (phi < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Wilson-Hilferty: chi2_k(p) / k ~ (1 - 2/(9k) + z_p sqrt(2/(9k)))^3.
double ChiSquareMeanQuantile(int64_t k, double p) {
  const double a = 2.0 / (9.0 * static_cast<double>(k));
  const double c = 1.0 - a + NormalQuantile(p) * std::sqrt(a);
  return c > 0 ? c * c * c : 0.0;
}

}  // namespace

NisBounds ChiSquareMeanBounds(int64_t samples, double probability) {
  const double tail = 0.5 * (1.0 - probability);
  return NisBounds{ChiSquareMeanQuantile(samples, tail), ChiSquareMeanQuantile(samples, 1.0 - tail)};
}

NisWindow::NisWindow(int64_t window_samples, double probability, double tolerance) : window_(window_samples) {
  const NisBounds strict = ChiSquareMeanBounds(window_samples, probability);
  bounds_ = NisBounds{strict.lower / tolerance, strict.upper * tolerance};
}

void NisWindow::Add(double sum, int64_t count) {
  if (count <= 0) return;
  batches_.push_back({sum, count});
  sum_ += sum;
  count_ += count;
  while (count_ - batches_.front().count >= window_) {
    sum_ -= batches_.front().sum;
    count_ -= batches_.front().count;
    batches_.pop_front();
  }
  // Re-summed when the window has turned over, so that the subtractions cannot drift.
  if (batches_.size() == 1) sum_ = batches_.front().sum;
}

NisWindow::Verdict NisWindow::verdict() const {
  if (count_ < window_) return Verdict::kNotEnoughSamples;
  const double m = mean();
  if (m > bounds_.upper) return Verdict::kAbove;
  if (m < bounds_.lower) return Verdict::kBelow;
  return Verdict::kWithin;
}

}  // namespace hotfire::metrics
