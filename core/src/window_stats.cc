#include "hotfire/window_stats.h"

#include <algorithm>
#include <cstdint>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {

namespace window_stats_internal {

absl::Status ValidateWindow(int64_t window) {
  if (window < 1) {
    return absl::InvalidArgumentError(absl::StrCat("window: must be >= 1, got ", window));
  }
  return absl::OkStatus();
}

}  // namespace window_stats_internal

template <bool kWithVariance>
void BasicRollingMean<kWithVariance>::Rebase() {
  // The new shift only needs to be close to the mean (so that x - shift_ is small); the running
  // estimate is that. The sums are then recomputed from the ring, compensated, so that the
  // rounding error the plain per-push updates gathered since the last re-base is dropped:
  // O(window) once every rebase_period_ (>= window) pushes.
  shift_ = shift_ + sum_ * inverse_count_;
  const double* const ring = ring_.data();
  if constexpr (kWithVariance) {
    window_stats_internal::CompensatedPairSum sums;
    for (int64_t i = 0; i < count_; ++i) {
      const double d = ring[i] - shift_;
      sums.Add(window_stats_internal::DoublePair{d, d * d});
    }
    const window_stats_internal::DoublePair value = sums.value();
    sum_ = value[0];
    sum_squares_ = value[1];
  } else {
    window_stats_internal::CompensatedSum sum;
    for (int64_t i = 0; i < count_; ++i) sum.Add(ring[i] - shift_);
    sum_ = sum.value();
  }
}

template <bool kWithVariance>
void BasicRollingMean<kWithVariance>::Clear() {
  until_rebase_ = rebase_period_;
  next_ = 0;
  count_ = 0;
  run_ = 0;
  last_ = std::numeric_limits<double>::quiet_NaN();
  inverse_count_ = 0.0;
  shift_ = 0.0;
  sum_ = 0.0;
  sum_squares_ = 0.0;
}

template class BasicRollingMean<true>;
template class BasicRollingMean<false>;

absl::StatusOr<RollingMaxAbs> RollingMaxAbs::Create(int64_t window) {
  if (absl::Status status = window_stats_internal::ValidateWindow(window); !status.ok()) return status;
  return RollingMaxAbs(window);
}

RollingMaxAbs::RollingMaxAbs(int64_t window)
    : window_(window), block_(static_cast<size_t>(window <= kScanWindow ? kScanWindow : window), 0.0) {}

void RollingMaxAbs::CompleteBlock() {
  // block_[j] = max(|x_j|, ..., |x_{window-1}|) of the block just completed: the part of it that
  // the window ending at offset j - 1 of the next block still covers (block_[0]: the window that
  // is this block).
  double* const block = block_.data();
  double suffix = block[window_ - 1];
  for (int64_t j = window_ - 2; j >= 0; --j) {
    suffix = block[j] > suffix ? block[j] : suffix;
    block[j] = suffix;
  }
  offset_ = 0;
  head_max_ = 0.0;
}

void RollingMaxAbs::Clear() {
  std::fill(block_.begin(), block_.end(), 0.0);
  offset_ = 0;
  head_max_ = 0.0;
  max_ = 0.0;
  pushed_ = 0;
}

}  // namespace hotfire
