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

namespace {

using window_stats_internal::CompensatedPairSum;
using window_stats_internal::CompensatedSum;
using window_stats_internal::DoublePair;

// The four lanes of two pair sums as one compensated value.
double Total(CompensatedPairSum low, const CompensatedPairSum& high) {
  low.Merge(high);
  CompensatedSum total;
  total.Add(low.sum[0]);
  total.Add(low.sum[1]);
  total.compensation += low.compensation[0] + low.compensation[1];
  return total.value();
}

// The compensated sum of ring[0, n) - shift and, with kSquares, of its squares, in four
// independent lanes: slots 4j, 4j + 1 (one pair sum) and 4j + 2, 4j + 3 (another), the last n % 4
// slots in the first lane; merged at the end. A single compensated sum is a chain of dependent
// additions, three cycles a value: the re-bases cost kind 0 about 3 ns a sample that way
// (docs/performance.md, "Third round"). Every lane is compensated, so the result is as close to
// exact as the one-lane sum, though its last bit may differ from it. The deviations are summed
// the same way with or without the squares, so both rolling means keep the same sum, bit for bit.
template <bool kSquares>
void LaneSums(const double* ring, int64_t n, double shift, double* sum, double* sum_squares) {
  CompensatedPairSum low, high, squares_low, squares_high;
  const DoublePair shifts = {shift, shift};
  int64_t i = 0;
  for (; i + 3 < n; i += 4) {
    const DoublePair d_low = DoublePair{ring[i], ring[i + 1]} - shifts;
    const DoublePair d_high = DoublePair{ring[i + 2], ring[i + 3]} - shifts;
    low.Add(d_low);
    high.Add(d_high);
    if constexpr (kSquares) {
      squares_low.Add(d_low * d_low);
      squares_high.Add(d_high * d_high);
    }
  }
  for (; i < n; ++i) {
    const double d = ring[i] - shift;
    low.Add(DoublePair{d, 0.0});
    if constexpr (kSquares) squares_low.Add(DoublePair{d * d, 0.0});
  }
  *sum = Total(low, high);
  if constexpr (kSquares) *sum_squares = Total(squares_low, squares_high);
}

}  // namespace

template <bool kWithVariance>
void BasicRollingMean<kWithVariance>::Rebase() {
  // The new shift only needs to be close to the mean (so that x - shift_ is small); the running
  // estimate is that. The sums are then recomputed from the ring, compensated (LaneSums), so that
  // the rounding error the plain per-push updates gathered since the last re-base is dropped:
  // O(window) once every rebase_period_ (>= window) pushes.
  shift_ = shift_ + sum_ * inverse_count_;
  double unused_squares = 0.0;
  LaneSums<kWithVariance>(ring_.data(), count_, shift_, &sum_, kWithVariance ? &sum_squares_ : &unused_squares);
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
