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
// inlines them; only the O(window) re-base and block completion are out of line.
#ifndef HOTFIRE_WINDOW_STATS_H_
#define HOTFIRE_WINDOW_STATS_H_

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace hotfire {

namespace window_stats_internal {

// Neumaier's compensated sum: value() carries about twice the precision of a plain sum. Used by
// the re-base of the rolling means, which recomputes their sums from the ring buffer (in
// independent lanes, CompensatedPairSum, merged at the end).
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
  // Adds another pair sum (lane by lane): its sum as one more value, its compensation to ours.
  void Merge(const CompensatedPairSum& other) {
    Add(other.sum);
    compensation += other.compensation;
  }
  DoublePair value() const { return sum + compensation; }
};

absl::Status ValidateWindow(int64_t window);

}  // namespace window_stats_internal

// Mean (and, with kWithVariance, population variance) of the last `window` values pushed.
//
// O(1) per Push whatever the window: running sums of (x - shift), where shift is re-based to the
// current mean by an exact recomputation from the ring buffer (compensated summation there) every
// rebase_period() pushes: the window, or for windows below kMinRebasePeriod the smallest multiple
// of the window that reaches it (so that a small window does not pay a call and a periodic branch
// every few pushes). Amortised O(1); rounding error cannot accumulate beyond one period of
// updates, and a 6e6 offset with 50 of noise keeps full precision. Between re-bases the sums are
// plain: each Push adds the change the entering and the leaving value make together,
// (x - x_old) to the sum of deviations and (x - x_old)(d + d_old) = d^2 - d_old^2 to the sum of
// squares (d = x - shift, d_old = x_old - shift), one rounding each. The window's 1/count is kept
// (computed while the window fills, constant afterwards) and multiplied, not divided by.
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
  static constexpr int64_t kMinRebasePeriod = 64;

  // window >= 1; InvalidArgumentError "window: must be >= 1, got N" otherwise.
  static absl::StatusOr<BasicRollingMean> Create(int64_t window) {
    if (absl::Status status = window_stats_internal::ValidateWindow(window); !status.ok()) return status;
    return BasicRollingMean(window);
  }

  void Push(double x) {
    double* const slot = &ring_[static_cast<size_t>(next_)];
    if (count_ == window_) [[likely]] {
      // The oldest value leaves as the new one enters: one update of each sum.
      const double old = *slot;
      const double change = x - old;
      sum_ += change;
      if constexpr (kWithVariance) {
        sum_squares_ += change * ((x - shift_) + (old - shift_));  // d^2 - d_old^2
      }
    } else {
      Fill(x);
    }
    *slot = x;
    // A new run of equal values starts at this push unless x repeats the last value (a NaN
    // never does). last_ is NaN while the window is empty, so Mean() reads NaN then.
    run_ = x == last_ ? run_ + 1 : 1;
    last_ = x;
    const int64_t next = next_ + 1;
    next_ = next == window_ ? 0 : next;
    // The window is full at every re-base: the period is a multiple of the window. A count down
    // rather than a comparison of the pushes with the next re-base's: one decrement and a flag.
    if (--until_rebase_ == 0) [[unlikely]] {
      until_rebase_ = rebase_period_;
      Rebase();
    }
  }

  int64_t count() const { return count_; }  // min(values pushed since Clear, window)
  bool full() const { return count_ == window_; }
  int64_t window() const { return window_; }
  int64_t rebase_period() const { return rebase_period_; }

  // Of the values in the window; NaN if empty.
  double Mean() const {
    if (EqualRun()) return last_;  // also the empty window: last_ is NaN then
    return shift_ + sum_ * inverse_count_;
  }

  // Population: sum of squared deviations / count(); NaN if empty.
  double Variance() const
    requires kWithVariance
  {
    if (EqualRun()) return count_ == 0 ? std::numeric_limits<double>::quiet_NaN() : 0.0;
    const double mean_d = sum_ * inverse_count_;
    const double variance = sum_squares_ * inverse_count_ - mean_d * mean_d;
    return variance > 0.0 ? variance : 0.0;
  }

  void Clear();  // forget every value; the window length is kept

 private:
  explicit BasicRollingMean(int64_t window)
      : window_(window),
        rebase_period_(window >= kMinRebasePeriod ? window
                                                  : window * ((kMinRebasePeriod + window - 1) / window)),
        until_rebase_(rebase_period_),
        ring_(static_cast<size_t>(window), 0.0) {}
  // While the window fills: the value only enters.
  void Fill(double x) {
    if (count_ == 0) shift_ = x;  // keeps x - shift_ small (and exact) from the first value on
    ++count_;
    inverse_count_ = 1.0 / static_cast<double>(count_);
    const double d = x - shift_;
    sum_ += d;
    if constexpr (kWithVariance) sum_squares_ += d * d;
  }
  void Rebase();
  // Every value in the window is the last one (true for an empty window).
  bool EqualRun() const { return run_ >= count_; }

  int64_t window_;
  int64_t rebase_period_;     // a multiple of window_, >= min(window_, kMinRebasePeriod)
  int64_t until_rebase_;      // pushes until the next re-base (rebase_period_ after one)
  std::vector<double> ring_;  // the last count_ values; ring_[next_] is the oldest when full
  int64_t next_ = 0;          // where the next value goes
  int64_t count_ = 0;
  int64_t run_ = 0;           // how many of the last values pushed are equal (0 when empty)
  double last_ = std::numeric_limits<double>::quiet_NaN();  // the last value pushed
  double inverse_count_ = 0.0;  // 1 / count_
  double shift_ = 0.0;
  double sum_ = 0.0;          // of (x - shift_) over the window
  double sum_squares_ = 0.0;  // of (x - shift_)^2 over the window (kWithVariance only)
};

// Defined in window_stats.cc for these two only.
extern template class BasicRollingMean<true>;
extern template class BasicRollingMean<false>;

using RollingMeanVariance = BasicRollingMean<true>;  // Mean and Variance (the std delta, Eq. 8)
using RollingMean = BasicRollingMean<false>;         // Mean only (a residual's reference)

// Max |x| over the last `window` values pushed, by van Herk / Gil-Werman blocks: the pushes are
// cut into blocks of `window`; the window ending at a push is the tail of the previous block
// (from the current offset on) plus the head of the current block (up to the offset). So
// MaxAbs = max(suffix maximum of the previous block at the offset, running maximum of the current
// block). One ring of `window` slots holds both: slots before the offset hold the current
// block's |x|, slots from the offset on the previous block's suffix maxima, which are computed in
// place when a block completes (O(window) once every window pushes, amortised O(1); no
// data-dependent branch per push).
// Windows up to kScanWindow instead keep, between pushes, the window's values that the next push
// keeps (the newest window - 1) in a ring of kScanWindow slots, every other slot 0. A push scans
// the ring (a fixed cost, and independent of the value pushed, so its loads and maxima run ahead
// of it), takes the max with the new |x|, stores it and zeroes the slot of the value that leaves
// on the next push: a block completing every few pushes would cost a call and a short-period
// branch, and a scan after storing the new value would wait for the store.
// The maximum is exact (no rounding), so either way the result is the same double as a naive scan.
//
// A NaN pushed counts as +infinity while it is in the window (MaxAbs is then +inf), like an
// infinity pushed: a non-finite value makes the maximum non-finite while it is in the window.
class RollingMaxAbs {
 public:
  static constexpr int64_t kScanWindow = 16;

  // window >= 1; InvalidArgumentError "window: must be >= 1, got N" otherwise.
  static absl::StatusOr<RollingMaxAbs> Create(int64_t window);

  void Push(double x) {
    double a = std::fabs(x);
    a = a == a ? a : std::numeric_limits<double>::infinity();  // NaN counts as +inf
    ++pushed_;
    if (window_ <= kScanWindow) {
      const double others = ScanMax();  // of the values that stay in the window
      max_ = a > others ? a : others;
      double* const ring = block_.data();
      ring[offset_] = a;
      const int64_t next = offset_ + 1;
      offset_ = next == window_ ? 0 : next;
      ring[offset_] = 0.0;  // the oldest value: it leaves on the next push
      return;
    }
    block_[static_cast<size_t>(offset_)] = a;
    head_max_ = a > head_max_ ? a : head_max_;
    if (++offset_ == window_) [[unlikely]] CompleteBlock();
  }

  int64_t count() const { return pushed_ < window_ ? pushed_ : window_; }
  bool full() const { return pushed_ >= window_; }
  int64_t window() const { return window_; }

  double MaxAbs() const {  // NaN if empty
    if (pushed_ == 0) return std::numeric_limits<double>::quiet_NaN();
    if (window_ <= kScanWindow) return max_;
    // Before the first block completes the slots from offset_ on are 0: the max is head_max_.
    const double tail_max = block_[static_cast<size_t>(offset_)];
    return tail_max > head_max_ ? tail_max : head_max_;
  }

  void Clear();  // forget every value; the window length is kept

 private:
  explicit RollingMaxAbs(int64_t window);
  void CompleteBlock();  // suffix maxima of the completed block, in place; a new block starts
  // Max of the kScanWindow slots as a tree (no NaN in the slots). Scalar loads: a 16-byte load
  // of a slot just written by Push would not be forwarded from the 8-byte store and would stall.
  double ScanMax() const {
    static_assert(kScanWindow == 16, "ScanMax is written out for 16 slots");
    const double* const b = block_.data();
    const auto max = [](double x, double y) { return x > y ? x : y; };
    const auto max4 = [b, max](int i) { return max(max(b[i], b[i + 1]), max(b[i + 2], b[i + 3])); };
    return max(max(max4(0), max4(4)), max(max4(8), max4(12)));
  }

  int64_t window_;
  // Blocks: [0, offset_) this block's |x|, [offset_, window_) suffix maxima. Scan: the ring of
  // the newest window_ - 1 |x| (kScanWindow slots, the others 0), offset_ its cursor.
  std::vector<double> block_;
  int64_t offset_ = 0;         // position of the next push in the current block (or the ring)
  double head_max_ = 0.0;      // blocks: max of block_[0, offset_), 0 for an empty head
  double max_ = 0.0;           // scan: MaxAbs() once a value was pushed
  int64_t pushed_ = 0;
};

}  // namespace hotfire

#endif  // HOTFIRE_WINDOW_STATS_H_
