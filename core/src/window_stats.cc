#include "hotfire/window_stats.h"

#include <cmath>
#include <cstdint>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

absl::Status ValidateWindow(int64_t window) {
  if (window < 1) {
    return absl::InvalidArgumentError(absl::StrCat("window: must be >= 1, got ", window));
  }
  return absl::OkStatus();
}

}  // namespace

void RollingMeanVariance::CompensatedSum::Add(double x) {
  const double t = sum + x;
  // Neumaier: recover the low-order bits lost by whichever operand is the smaller one.
  if (std::fabs(sum) >= std::fabs(x)) {
    compensation += (sum - t) + x;
  } else {
    compensation += (x - t) + sum;
  }
  sum = t;
}

absl::StatusOr<RollingMeanVariance> RollingMeanVariance::Create(int64_t window) {
  if (absl::Status status = ValidateWindow(window); !status.ok()) return status;
  return RollingMeanVariance(window);
}

RollingMeanVariance::RollingMeanVariance(int64_t window)
    : window_(window), ring_(static_cast<size_t>(window), 0.0) {}

void RollingMeanVariance::Push(double x) {
  if (count_ == 0) shift_ = x;  // keeps x - shift_ small (and exact) from the first value on
  const bool equal_to_last = count_ > 0 && x == last_;
  if (count_ == window_) {
    // The oldest value leaves: remove exactly the terms it contributed (same shift_, same
    // rounding), so its own rounding error leaves with it.
    const double d_old = ring_[static_cast<size_t>(next_)] - shift_;
    sum_.Add(-d_old);
    sum_sq_.Add(-(d_old * d_old));
  } else {
    ++count_;
  }
  const double d = x - shift_;
  sum_.Add(d);
  sum_sq_.Add(d * d);
  ring_[static_cast<size_t>(next_)] = x;
  next_ = next_ + 1 == window_ ? 0 : next_ + 1;
  last_ = x;
  equal_run_ = equal_to_last ? (equal_run_ < window_ ? equal_run_ + 1 : window_) : 1;
  if (++pushes_since_rebase_ >= window_) Rebase();
}

void RollingMeanVariance::Rebase() {
  // The new shift only needs to be close to the mean (so that x - shift_ is small); the running
  // estimate is that. The sums are then recomputed exactly from the ring: O(window) once every
  // window pushes.
  shift_ = shift_ + sum_.value() / static_cast<double>(count_);
  sum_ = CompensatedSum();
  sum_sq_ = CompensatedSum();
  for (int64_t i = 0; i < count_; ++i) {
    const double d = ring_[static_cast<size_t>(i)] - shift_;
    sum_.Add(d);
    sum_sq_.Add(d * d);
  }
  pushes_since_rebase_ = 0;
}

double RollingMeanVariance::Mean() const {
  if (count_ == 0) return kNaN;
  if (equal_run_ >= count_) return last_;
  return shift_ + sum_.value() / static_cast<double>(count_);
}

double RollingMeanVariance::Variance() const {
  if (count_ == 0) return kNaN;
  if (equal_run_ >= count_) return 0.0;
  const double n = static_cast<double>(count_);
  const double mean_d = sum_.value() / n;
  const double variance = sum_sq_.value() / n - mean_d * mean_d;
  return variance > 0.0 ? variance : 0.0;
}

void RollingMeanVariance::Clear() {
  next_ = 0;
  count_ = 0;
  pushes_since_rebase_ = 0;
  equal_run_ = 0;
  shift_ = 0.0;
  last_ = 0.0;
  sum_ = CompensatedSum();
  sum_sq_ = CompensatedSum();
}

absl::StatusOr<RollingMaxAbs> RollingMaxAbs::Create(int64_t window) {
  if (absl::Status status = ValidateWindow(window); !status.ok()) return status;
  return RollingMaxAbs(window);
}

RollingMaxAbs::RollingMaxAbs(int64_t window)
    : window_(window), deque_(static_cast<size_t>(window), Entry{0, 0.0}) {}

void RollingMaxAbs::Push(double x) {
  const int64_t index = pushed_;
  // At most one entry expires per push: indices in the deque are distinct and increasing.
  if (size_ > 0 && deque_[static_cast<size_t>(head_)].index <= index - window_) {
    head_ = head_ + 1 == window_ ? 0 : head_ + 1;
    --size_;
  }
  const double a = std::fabs(x);
  // Entries no larger than the new value can never be the maximum again.
  while (size_ > 0) {
    int64_t back = head_ + size_ - 1;
    if (back >= window_) back -= window_;
    if (deque_[static_cast<size_t>(back)].abs > a) break;
    --size_;
  }
  int64_t slot = head_ + size_;
  if (slot >= window_) slot -= window_;
  deque_[static_cast<size_t>(slot)] = Entry{index, a};
  ++size_;
  ++pushed_;
}

double RollingMaxAbs::MaxAbs() const {
  if (size_ == 0) return kNaN;
  return deque_[static_cast<size_t>(head_)].abs;
}

void RollingMaxAbs::Clear() {
  head_ = 0;
  size_ = 0;
  pushed_ = 0;
}

}  // namespace hotfire
