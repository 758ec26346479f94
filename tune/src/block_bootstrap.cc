#include "hotfire/tune/block_bootstrap.h"

#include <algorithm>
#include <cmath>

namespace hotfire::tune {

void MovingBlockResample(std::span<const double> values, int64_t block, std::mt19937_64& rng,
                         std::vector<double>* out) {
  const int64_t n = static_cast<int64_t>(values.size());
  out->resize(n);
  if (n == 0) return;
  const int64_t b = std::clamp<int64_t>(block, 1, n);
  std::uniform_int_distribution<int64_t> start(0, n - b);
  for (int64_t filled = 0; filled < n;) {
    const int64_t from = start(rng);
    const int64_t count = std::min(b, n - filled);
    std::copy_n(values.begin() + from, count, out->begin() + filled);
    filled += count;
  }
}

LocalScale LocalMeanStd(std::span<const double> values, int64_t window) {
  const int64_t n = static_cast<int64_t>(values.size());
  LocalScale scale;
  scale.mean.resize(n);
  scale.std.resize(n);
  if (n == 0) return scale;
  // Prefix sums about the overall mean, so that a residual far from 0 keeps its digits.
  double offset = 0.0;
  for (double v : values) offset += v;
  offset /= static_cast<double>(n);
  std::vector<double> sum(n + 1, 0.0), sum_squares(n + 1, 0.0);
  for (int64_t i = 0; i < n; ++i) {
    const double d = values[i] - offset;
    sum[i + 1] = sum[i] + d;
    sum_squares[i + 1] = sum_squares[i] + d * d;
  }
  const int64_t half = std::max<int64_t>(window, 1) / 2;
  for (int64_t i = 0; i < n; ++i) {
    const int64_t lo = std::max<int64_t>(0, i - half);
    const int64_t hi = std::min<int64_t>(n, i + half + 1);
    const double count = static_cast<double>(hi - lo);
    const double m = (sum[hi] - sum[lo]) / count;
    scale.mean[i] = offset + m;
    scale.std[i] = std::sqrt(std::max(0.0, (sum_squares[hi] - sum_squares[lo]) / count - m * m));
  }
  return scale;
}

void LocallyScaledResample(std::span<const double> values, const LocalScale& scale, int64_t block, std::mt19937_64& rng,
                           std::vector<double>* out) {
  const int64_t n = static_cast<int64_t>(values.size());
  std::vector<double> z(n);
  for (int64_t i = 0; i < n; ++i) z[i] = scale.std[i] > 0.0 ? (values[i] - scale.mean[i]) / scale.std[i] : 0.0;
  std::vector<double> resampled;
  MovingBlockResample(z, block, rng, &resampled);
  out->resize(n);
  for (int64_t i = 0; i < n; ++i) (*out)[i] = scale.mean[i] + scale.std[i] * resampled[i];
}

}  // namespace hotfire::tune
