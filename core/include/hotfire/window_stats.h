// Sliding-window statistics over the last `window` values pushed, in O(1) per value whatever the
// window: the building blocks of the adaptive CUSUM threshold (Eq. 8-11 of the paper).
//
// Units: whatever the caller pushes (residuals in Pa, in units of c, ...); Variance() is in that
// unit squared. Windows are counts of values, not durations.
//
// Value types with all storage allocated in Create: Push, Mean, Variance and MaxAbs never
// allocate. Not thread-safe: one owner steps an instance (copies are independent).
//
// Values pushed must be finite (the detectors only push residuals of valid samples); a
// non-finite value makes the statistics non-finite while it is in the window.
#ifndef HOTFIRE_WINDOW_STATS_H_
#define HOTFIRE_WINDOW_STATS_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"

namespace hotfire {

// Mean and population variance of the last `window` values pushed.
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
class RollingMeanVariance {
 public:
  // window >= 1; InvalidArgumentError "window: must be >= 1, got N" otherwise.
  static absl::StatusOr<RollingMeanVariance> Create(int64_t window);

  void Push(double x);

  int64_t count() const { return count_; }  // min(values pushed since Clear, window)
  bool full() const { return count_ == window_; }
  int64_t window() const { return window_; }

  double Mean() const;      // of the values in the window; NaN if empty
  double Variance() const;  // population: sum of squared deviations / count(); NaN if empty

  void Clear();  // forget every value; the window length is kept

 private:
  // Neumaier's compensated sum: value() carries about twice the precision of a plain sum.
  struct CompensatedSum {
    double sum = 0.0;
    double compensation = 0.0;
    void Add(double x);
    double value() const { return sum + compensation; }
  };

  explicit RollingMeanVariance(int64_t window);
  void Rebase();

  int64_t window_;
  std::vector<double> ring_;  // the last count_ values; ring_[next_] is the oldest when full
  int64_t next_ = 0;          // where the next value goes
  int64_t count_ = 0;
  int64_t pushes_since_rebase_ = 0;
  int64_t equal_run_ = 0;     // how many trailing values equal the last one (capped at window_)
  double last_ = 0.0;         // the last value pushed
  double shift_ = 0.0;
  CompensatedSum sum_;        // of (x - shift_) over the window
  CompensatedSum sum_sq_;     // of (x - shift_)^2 over the window
};

// Max |x| over the last `window` values pushed: a monotonic deque (indices with non-increasing
// |x|) stored in a fixed ring of `window` slots, so no allocation after Create; amortised O(1)
// per Push (each value enters and leaves the deque once).
class RollingMaxAbs {
 public:
  // window >= 1; InvalidArgumentError "window: must be >= 1, got N" otherwise.
  static absl::StatusOr<RollingMaxAbs> Create(int64_t window);

  void Push(double x);

  int64_t count() const { return pushed_ < window_ ? pushed_ : window_; }
  bool full() const { return pushed_ >= window_; }
  int64_t window() const { return window_; }

  double MaxAbs() const;  // NaN if empty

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
