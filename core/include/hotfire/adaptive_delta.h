// The adaptive CUSUM threshold delta(t) of the paper, Eq. (8)-(11), plus the documented
// extensions of DeltaConfig (guard gap, floor, freeze while flagged, calibration freeze).
//
// Units: delta is in the residual's unit (Pa for the Kalman residual, units of c for RLS).
// Windows are in samples (Step calls).
//
// A value type: Step touches only *this, never allocates (the window storage is sized in Create),
// never fails, and costs the same whatever theta (amortised O(1), window_stats.h). Not
// thread-safe: one owner steps an instance; copies are independent.
//
// Conventions (they make Hotfire's numbers comparable with any other implementation):
// - The window is the last theta residuals INCLUDING the current one (Eq. 8 sums i = t-theta..t).
//   With guard_samples g > 0 the window is the theta residuals ending g samples before the
//   current one (r(t-g-theta+1) .. r(t-g)), so a fault does not raise its own threshold at once.
// - Until the window holds theta residuals there is no delta (ready=false, delta NaN): the first
//   theta+g-1 Step calls are warm-up, the (theta+g)-th returns the first delta.
// - kStandardDeviation: raw(t) = t_det * population standard deviation of the window (divide by
//   theta) about the window's own mean, Eq. (8). kMaxAbs: raw(t) = t_det * max |r| over the
//   window, Eq. (10). kFixed: delta = fixed_delta from the first sample on (ready at once; theta,
//   guard and alpha unused).
// - The filter starts at the first raw value (on the first ready sample, whatever the flags),
//   then delta(t) = alpha*delta(t-1) + (1-alpha)*raw(t), Eq. (9) and (11), evaluated in that
//   order in double.
// - Floor: the delta used is max(filtered, floor); the filter keeps the unfloored value;
//   at_floor when floor > 0 and filtered < floor.
// - freeze_while_flagged: on a sample whose previous sample had a flag up, and on the
//   holdoff_samples samples after the last such sample, the filtered delta is held (the window
//   still ingests the residual so the statistics stay current). Section 7.2 of the paper.
// - calibration_samples N > 0 (section 6.2): the first N ready samples have calibrating=true and
//   adapt as usual; from the (N+1)-th ready sample on, delta is frozen at its last value for the
//   rest of the run. The same counting applies to kFixed (there is nothing to learn, but the
//   samples are still reported as calibrating, so a detector's states do not depend on method).
#ifndef HOTFIRE_ADAPTIVE_DELTA_H_
#define HOTFIRE_ADAPTIVE_DELTA_H_

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/ieee_sqrt.h"
#include "hotfire/run_config.h"
#include "hotfire/window_stats.h"

namespace hotfire {

struct DeltaStep {
  double delta;      // delta to use for this sample's decision; NaN while !ready
  bool ready;        // false during warm-up
  bool calibrating;  // DeltaConfig::calibration_samples: delta still being learned
  bool at_floor;     // the filtered delta was below DeltaConfig::floor and was raised to it
};

class AdaptiveDelta {
 public:
  // Upper bound on theta_samples + guard_samples: the window's memory is bounded (80 MB).
  static constexpr int64_t kMaxWindowSamples = 10'000'000;

  // Validates: theta_samples >= 2 (std/max), t_det > 0 and finite, alpha in [0, 1),
  // fixed_delta > 0 and finite (fixed), guard_samples >= 0, floor >= 0 and finite,
  // holdoff_samples >= 0, calibration_samples >= 0, theta_samples + guard_samples <=
  // kMaxWindowSamples (std/max). InvalidArgumentError whose message starts with the field name
  // relative to DeltaConfig ("theta_samples: must be >= 2, got 1"); the caller prefixes the path.
  static absl::StatusOr<AdaptiveDelta> Create(const DeltaConfig& config);

  // r: this sample's residual (finite: the caller does not call Step for invalid samples).
  // flag_up_on_previous_sample: whether either CUSUM flag was raised on the previous sample Step
  // was called for.
  DeltaStep Step(double r, bool flag_up_on_previous_sample);

  // Number of Step calls that return ready=false before the first ready one: theta + guard - 1
  // (0 for kFixed).
  int64_t warmup_samples() const;

  const DeltaConfig& config() const { return config_; }

 private:
  explicit AdaptiveDelta(const DeltaConfig& config);
  double RawDelta() const;
  // Step in general: guard gap, freeze while flagged, calibration, kFixed. Writes *out rather
  // than returning the struct: the inline caller then merges plain fields, not a packed return.
  void StepExtended(double r, bool flag_up_on_previous_sample, DeltaStep* out);

  DeltaConfig config_;
  double one_minus_alpha_;  // 1 - alpha of Eq. (9)/(11), computed once
  // std or max without guard, freeze or calibration: Step takes a short path. Fixed at creation.
  bool plain_;
  std::optional<RollingMeanVariance> mean_variance_;  // kStandardDeviation only
  std::optional<RollingMaxAbs> max_abs_;              // kMaxAbs only
  std::vector<double> guard_ring_;  // the last guard_samples residuals, not yet in the window
  int64_t guard_next_ = 0;
  int64_t steps_ = 0;               // Step calls so far
  bool have_filtered_ = false;
  double filtered_ = 0.0;           // Eq. (9)/(11) state, unfloored
  int64_t hold_remaining_ = 0;      // holdoff samples left after the last flagged one
  int64_t ready_samples_ = 0;       // ready Step calls so far (for calibration)
};

// Step and RawDelta are defined here, inline, because they run on every sample of a detector.

inline double AdaptiveDelta::RawDelta() const {
  switch (config_.method) {
    case DeltaMethod::kStandardDeviation:
      return config_.t_det * IeeeSqrt(mean_variance_->Variance());  // Eq. (8)
    case DeltaMethod::kMaxAbs:
      return config_.t_det * max_abs_->MaxAbs();  // Eq. (10)
    case DeltaMethod::kFixed:
      break;
  }
  return config_.fixed_delta;
}

inline DeltaStep AdaptiveDelta::Step(double r, bool flag_up_on_previous_sample) {
  if (!plain_) [[unlikely]] {
    DeltaStep out;
    StepExtended(r, flag_up_on_previous_sample, &out);
    return out;
  }
  // The paper's Eq. (8)-(11) with none of the extensions (a floor aside): what StepExtended
  // computes in that case, without its bookkeeping.
  if (config_.method == DeltaMethod::kStandardDeviation) {
    mean_variance_->Push(r);
    if (!mean_variance_->full()) return DeltaStep{std::numeric_limits<double>::quiet_NaN(), false, false, false};
  } else {
    max_abs_->Push(r);
    if (!max_abs_->full()) return DeltaStep{std::numeric_limits<double>::quiet_NaN(), false, false, false};
  }
  const double raw = RawDelta();
  // Eq. (9) / (11); the filter starts at the first raw value.
  filtered_ = have_filtered_ ? config_.alpha * filtered_ + one_minus_alpha_ * raw : raw;
  have_filtered_ = true;
  // The floor is >= 0 and the filtered delta is never < 0, so a floor of 0 is never reached.
  const bool at_floor = filtered_ < config_.floor;
  return DeltaStep{at_floor ? config_.floor : filtered_, true, false, at_floor};
}

}  // namespace hotfire

#endif  // HOTFIRE_ADAPTIVE_DELTA_H_
