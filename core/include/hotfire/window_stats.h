// Sliding-window statistics over the last `window` values pushed, in O(1) per value whatever the
// window: the building blocks of the adaptive CUSUM threshold (Eq. 8-11 of the paper) and of the
// residuals' reference means.
//
// Units: whatever the caller pushes (residuals in Pa, in units of c, ...); Variance() is in that
// unit squared. Windows are counts of values, not durations.
//
// Value types with all storage allocated in Create: Push, Mean, Variance and MaxAbs never
// allocate. Not thread-safe: one owner steps an instance (copies are independent).
//
// Values pushed must be finite (the detectors only push residuals of valid samples); a
// non-finite value makes the statistics non-finite while it is in the window.
//
// Push and the accessors are defined in this header so that the per-sample path of a detector
// inlines them; only the O(window) re-base is out of line.
#ifndef HOTFIRE_WINDOW_STATS_H_
#define HOTFIRE_WINDOW_STATS_H_

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace hotfire {

namespace window_stats_internal {

// Neumaier's compensated sum: value() carries about twice the precision of a plain sum.
// Neumaier adds the rounding error of each addition, (sum - t) + x or (x - t) + sum depending on
// which operand is larger in magnitude; both are exact, so that error is the exact error of the
// addition (+0 when there is none). Knuth's TwoSum computes the same exact error, hence the same
// double (also +0 when there is none), without the data-dependent branch, which a sum of
// deviations hovering about 0 mispredicts often.
struct CompensatedSum {
  double sum = 0.0;
  double compensation = 0.0;
  void Add(double x) {
    const double t = sum + x;
    const double x_part = t - sum;
    compensation += (sum - (t - x_part)) + (x - x_part);
    sum = t;
  }
  double value() const { return sum + compensation; }
};

// Two CompensatedSums side by side (the deviations and their squares), added in one vector
// operation (GCC/Clang vector extension: SSE2 on x86-64, scalar code elsewhere). Vector
// arithmetic is IEEE lane by lane, so each lane rounds exactly as its scalar sum would.
using DoublePair = double __attribute__((vector_size(16)));
struct CompensatedPairSum {
  DoublePair sum = {0.0, 0.0};
  DoublePair compensation = {0.0, 0.0};
  void Add(DoublePair x) {
    const DoublePair t = sum + x;
    const DoublePair x_part = t - sum;
    compensation += (sum - (t - x_part)) + (x - x_part);
    sum = t;
  }
  DoublePair value() const { return sum + compensation; }
};

absl::Status ValidateWindow(int64_t window);

}  // namespace window_stats_internal

// Mean (and, with kWithVariance, population variance) of the last `window` values pushed.
//
// O(1) per Push whatever the window: running sums of (x - shift), where shift is re-based to the
// current mean every `window` pushes by an exact recomputation from the ring buffer (amortised
// O(1)), so rounding error cannot accumulate and a 6e6 offset with 50 of noise keeps full
// precision. The running sums are compensated (Neumaier) so that the error of the sums stays at
// one rounding of their value however many values entered and left the window since the last
// re-base; x - shift is exact when x and shift are within a factor 2 of each other (Sterbenz).
//
// Variance is clamped >= 0, and is exactly 0 (with Mean() exactly the value) when every value in
// the window is the same double: the run of equal trailing values is tracked for that.
//
// The mean is computed the same way with or without the variance (the sum of squares never
// feeds the mean or the re-base), so RollingMean::Mean() and RollingMeanVariance::Mean() agree
// bit for bit; RollingMean just skips the sum of squares.
template <bool kWithVariance>
class BasicRollingMean {
 public:
  // window >= 1; InvalidArgumentError "window: must be >= 1, got N" otherwise.
  static absl::StatusOr<BasicRollingMean> Create(int64_t window) {
    if (absl::Status status = window_stats_internal::ValidateWindow(window); !status.ok()) return status;
    return BasicRollingMean(window);
  }

  void Push(double x) {
    if (count_ == 0) shift_ = x;  // keeps x - shift_ small (and exact) from the first value on
    const bool equal_to_last = count_ > 0 && x == last_;
    double* const slot = &ring_[static_cast<size_t>(next_)];
    if (count_ == window_) {
      // The oldest value leaves: remove exactly the terms it contributed (same shift_, same
      // rounding), so its own rounding error leaves with it.
      const double d_old = *slot - shift_;
      if constexpr (kWithVariance) {
        sums_.Add(window_stats_internal::DoublePair{-d_old, -(d_old * d_old)});
      } else {
        sums_.Add(-d_old);
      }
    } else {
      ++count_;
    }
    const double d = x - shift_;
    if constexpr (kWithVariance) {
      sums_.Add(window_stats_internal::DoublePair{d, d * d});
    } else {
      sums_.Add(d);
    }
    *slot = x;
    last_ = x;
    equal_run_ = equal_to_last ? (equal_run_ < window_ ? equal_run_ + 1 : window_) : 1;
    // Re-based every window pushes since Clear: exactly when the ring's cursor wraps.
    if (++next_ == window_) {
      next_ = 0;
      Rebase();
    }
  }

  int64_t count() const { return count_; }  // min(values pushed since Clear, window)
  bool full() const { return count_ == window_; }
  int64_t window() const { return window_; }

  // Of the values in the window; NaN if empty.
  double Mean() const {
    if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
    if (equal_run_ >= count_) return last_;
    return shift_ + SumOfDeviations() / static_cast<double>(count_);
  }

  // Population: sum of squared deviations / count(); NaN if empty.
  double Variance() const
    requires kWithVariance
  {
    if (count_ == 0) return std::numeric_limits<double>::quiet_NaN();
    if (equal_run_ >= count_) return 0.0;
    const double n = static_cast<double>(count_);
    const window_stats_internal::DoublePair sums = sums_.value();
    const double mean_d = sums[0] / n;
    const double variance = sums[1] / n - mean_d * mean_d;
    return variance > 0.0 ? variance : 0.0;
  }

  void Clear();  // forget every value; the window length is kept

 private:
  // With the variance: lanes {sum of (x - shift_), sum of (x - shift_)^2}; without, the first.
  using Sums = std::conditional_t<kWithVariance, window_stats_internal::CompensatedPairSum,
                                  window_stats_internal::CompensatedSum>;

  explicit BasicRollingMean(int64_t window) : window_(window), ring_(static_cast<size_t>(window), 0.0) {}
  void Rebase();
  double SumOfDeviations() const {
    if constexpr (kWithVariance) {
      return sums_.value()[0];
    } else {
      return sums_.value();
    }
  }

  int64_t window_;
  std::vector<double> ring_;  // the last count_ values; ring_[next_] is the oldest when full
  int64_t next_ = 0;          // where the next value goes (also: pushes since the last re-base)
  int64_t count_ = 0;
  int64_t equal_run_ = 0;     // how many trailing values equal the last one (capped at window_)
  double last_ = 0.0;         // the last value pushed
  double shift_ = 0.0;
  Sums sums_;  // of (x - shift_) (and of its square) over the window
};

// Defined in window_stats.cc for these two only.
extern template class BasicRollingMean<true>;
extern template class BasicRollingMean<false>;

using RollingMeanVariance = BasicRollingMean<true>;  // Mean and Variance (the std delta, Eq. 8)
using RollingMean = BasicRollingMean<false>;         // Mean only (a residual's reference)

// Max |x| over the last `window` values pushed: a monotonic deque (indices with non-increasing
// |x|) stored in a fixed ring of `window` slots, so no allocation after Create; amortised O(1)
// per Push (each value enters and leaves the deque once).
class RollingMaxAbs {
 public:
  // window >= 1; InvalidArgumentError "window: must be >= 1, got N" otherwise.
  static absl::StatusOr<RollingMaxAbs> Create(int64_t window);

  void Push(double x) {
    const int64_t index = pushed_;
    Entry* const deque = deque_.data();
    // At most one entry expires per push: indices in the deque are distinct and increasing.
    if (size_ > 0 && deque[head_].index <= index - window_) {
      head_ = head_ + 1 == window_ ? 0 : head_ + 1;
      --size_;
    }
    const double a = std::fabs(x);
    // Entries no larger than the new value can never be the maximum again.
    while (size_ > 0) {
      int64_t back = head_ + size_ - 1;
      if (back >= window_) back -= window_;
      if (deque[back].abs > a) break;
      --size_;
    }
    int64_t slot = head_ + size_;
    if (slot >= window_) slot -= window_;
    deque[slot] = Entry{index, a};
    ++size_;
    ++pushed_;
  }

  int64_t count() const { return pushed_ < window_ ? pushed_ : window_; }
  bool full() const { return pushed_ >= window_; }
  int64_t window() const { return window_; }

  double MaxAbs() const {  // NaN if empty
    return size_ == 0 ? std::numeric_limits<double>::quiet_NaN() : deque_[static_cast<size_t>(head_)].abs;
  }

  void Clear();  // forget every value; the window length is kept

 private:
  struct Entry {
    int64_t index;  // position of the value in the push sequence since Clear
    double abs;
  };

  explicit RollingMaxAbs(int64_t window);

  int64_t window_;
  std::vector<Entry> deque_;  // ring of window_ slots; front at head_, size_ entries
  int64_t head_ = 0;
  int64_t size_ = 0;
  int64_t pushed_ = 0;
};

}  // namespace hotfire

#endif  // HOTFIRE_WINDOW_STATS_H_
