#include "hotfire/window_stats.h"

#include <cstdint>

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
  // estimate is that. The sums are then recomputed exactly from the ring: O(window) once every
  // window pushes.
  shift_ = shift_ + SumOfDeviations() / static_cast<double>(count_);
  sums_ = Sums();
  const double* const ring = ring_.data();
  for (int64_t i = 0; i < count_; ++i) {
    const double d = ring[i] - shift_;
    if constexpr (kWithVariance) {
      sums_.Add(window_stats_internal::DoublePair{d, d * d});
    } else {
      sums_.Add(d);
    }
  }
}

template <bool kWithVariance>
void BasicRollingMean<kWithVariance>::Clear() {
  next_ = 0;
  count_ = 0;
  equal_run_ = 0;
  shift_ = 0.0;
  last_ = 0.0;
  sums_ = Sums();
}

template class BasicRollingMean<true>;
template class BasicRollingMean<false>;

absl::StatusOr<RollingMaxAbs> RollingMaxAbs::Create(int64_t window) {
  if (absl::Status status = window_stats_internal::ValidateWindow(window); !status.ok()) return status;
  return RollingMaxAbs(window);
}

RollingMaxAbs::RollingMaxAbs(int64_t window)
    : window_(window), deque_(static_cast<size_t>(window), Entry{0, 0.0}) {}

void RollingMaxAbs::Clear() {
  head_ = 0;
  size_ = 0;
  pushed_ = 0;
}

}  // namespace hotfire
