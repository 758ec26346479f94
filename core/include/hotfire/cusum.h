// The two-sided CUSUM test of the paper, Eq. (7), with the decision rule S > lambda * delta.
//
// Units: the sums S1, S2 and delta are in the residual's unit (Pa, units of c, ...); lambda is a
// pure number.
//
// A value type: Step touches only *this, never allocates and never fails. Not thread-safe: one
// owner steps an instance; copies are independent.
//
// Conventions:
// - Eq. (7): S1(t) = max(S1(t-1) + r(t) - delta(t), 0), S2(t) = max(S2(t-1) - r(t) - delta(t), 0);
//   flag_s1 = S1(t) > lambda * delta(t), flag_s2 = S2(t) > lambda * delta(t) (strict).
//   Evaluated left to right in double, (S1 + r) - delta and (S2 - r) - delta, so that results
//   are bit-for-bit reproducible; a sum that is not > 0 is stored as +0.0.
// - restart_after_detection (Page's CUSUM): after a flagged sample the flagged direction's sum
//   restarts at 0 for the next sample; the step still reports the sum that made the decision.
// - sum_cap c > 0: after Eq. (7), S1 = min(S1, c lambda delta) and S2 likewise (c >= 1), so a
//   flag held up by a long fault drops within about (c - 1) lambda + 1 samples of the residual
//   returning within delta instead of as long again as the fault lasted.
// - Drift (StepWithDrift): the sums may subtract a drift other than delta while the decision stays
//   S > lambda * delta: S1(t) = max(S1(t-1) + r(t) - drift(t), 0), likewise S2. A held detector
//   passes drift = release_fraction * delta (FaultHoldConfig), hysteresis that keeps an open
//   episode while the residual stays off nominal. Step(r, delta) is StepWithDrift(r, delta, delta).
// - variance_guard_samples w > 0 (the variance guard): with h = lambda * delta, flag_s1 is raised
//   only when S1 > h on each of the last w samples (this one included) and S2 <= h / 2 on each of
//   them; flag_s2 likewise. Under a change of the residual's mean by mu > delta, E[S1] grows by
//   mu - delta per sample while S2 stays at 0; under a change of its spread both sums gather the
//   large excursions of either sign. variance_change is true when both sums exceeded h / 2 within
//   the last w samples: the detector then lets delta adapt instead of holding (detector.h).
//   A flag is raised at most w - 1 samples later than without the guard.
// - A non-finite r or delta (the caller should never pass one) leaves the sums unchanged and
//   raises no flag: the output is the current sums with both flags down.
#ifndef HOTFIRE_CUSUM_H_
#define HOTFIRE_CUSUM_H_

#include <cmath>
#include <cstdint>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "absl/status/statusor.h"
#include "hotfire/run_config.h"

namespace hotfire {

namespace cusum_internal {

// x > 0 ? x : +0.0 (so -0 and NaN give +0), as one maxsd: GCC compiles the conditional to a
// branch, which mispredicts whenever a sum hovers about 0 (short windows, small delta).
inline double PositivePart(double x) {
#if defined(__SSE2__)
  return _mm_cvtsd_f64(_mm_max_sd(_mm_set_sd(x), _mm_setzero_pd()));  // x > 0 ? x : 0
#else
  return x > 0.0 ? x : 0.0;
#endif
}

}  // namespace cusum_internal

struct CusumStep {
  double s1, s2;
  bool flag_s1, flag_s2;
  bool variance_change = false;  // the variance guard saw both sums build (off: always false)
};

class Cusum {
 public:
  static constexpr int64_t kMaxVarianceGuardSamples = 1'000'000;

  // lambda > 0 and finite; sum_cap 0 or in [1, 1e6]; variance_guard_samples in [0, 1e6]; target_false_alarms_per_hour >= 0 and
  // finite (turned into lambda before, by RunMonitor); episode_merge_gap_ns >= 0. InvalidArgumentError whose message starts
  // with the field name relative to CusumConfig ("lambda: must be > 0 and finite, got 0").
  static absl::StatusOr<Cusum> Create(const CusumConfig& config);

  // Eq. (7) with the decision rule; see the conventions above. Inline: the per-sample path.
  CusumStep Step(double r, double delta) { return StepWithDrift(r, delta, delta); }

  // Eq. (7) with `drift` subtracted instead of delta, deciding S > lambda * delta (drift finite,
  // >= 0; the caller derives it from delta).
  CusumStep StepWithDrift(double r, double delta, double drift) {
    // r + delta is finite only if both are (or if it overflowed: the exact test decides then).
    if (!std::isfinite(r + delta)) [[unlikely]] {
      if (!std::isfinite(r) || !std::isfinite(delta)) return CusumStep{s1_, s2_, false, false};
    }
    // Eq. (7) of the paper.
    const double up = s1_ + r - drift;
    const double down = s2_ - r - drift;
    const double s1 = cusum_internal::PositivePart(up);
    const double s2 = cusum_internal::PositivePart(down);
    const double threshold = config_.lambda * delta;
    // The paper's rule without a cap, a guard or Page's restart: one test of a flag fixed at
    // creation instead of three of the configuration.
    if (!plain_) [[unlikely]] return StepExtended(s1, s2, threshold);
    s1_ = s1;
    s2_ = s2;
    return CusumStep{s1, s2, s1 > threshold, s2 > threshold, false};
  }

  void Reset();  // both sums to 0 (and the variance guard's counters to a quiet start)

  double s1() const { return s1_; }
  double s2() const { return s2_; }
  const CusumConfig& config() const { return config_; }

 private:
  explicit Cusum(const CusumConfig& config)
      : config_(config),
        plain_(config.sum_cap == 0.0 && config.variance_guard_samples == 0 && !config.restart_after_detection),
        quiet1_(config.variance_guard_samples),
        quiet2_(config.variance_guard_samples) {}
  // After Eq. (7) with a cap, a guard or Page's restart: the rest of StepWithDrift.
  CusumStep StepExtended(double s1, double s2, double threshold);
  // The variance guard (see the conventions): updates the run counters and narrows the flags.
  void GuardFlags(double s1, double s2, double threshold, bool* flag_s1, bool* flag_s2, bool* variance_change);

  CusumConfig config_;
  bool plain_;  // sum_cap 0, no variance guard, no restart: StepWithDrift decides inline
  double s1_ = 0.0;
  double s2_ = 0.0;
  // Variance guard: consecutive samples with S > lambda delta (above) and with S <= lambda delta / 2
  // (quiet), each saturating at w.
  int64_t above1_ = 0;
  int64_t above2_ = 0;
  int64_t quiet1_ = 0;
  int64_t quiet2_ = 0;
};

}  // namespace hotfire

#endif  // HOTFIRE_CUSUM_H_
