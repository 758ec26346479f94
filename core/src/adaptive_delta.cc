#include "hotfire/adaptive_delta.h"

#include <cmath>
#include <cstdint>
#include <limits>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool UsesWindow(DeltaMethod method) { return method != DeltaMethod::kFixed; }

absl::Status Validate(const DeltaConfig& config) {
  const bool windowed = UsesWindow(config.method);
  if (config.method != DeltaMethod::kStandardDeviation && config.method != DeltaMethod::kMaxAbs &&
      config.method != DeltaMethod::kFixed) {
    return absl::InvalidArgumentError(
        absl::StrCat("method: unknown delta method ", static_cast<int>(config.method)));
  }
  if (windowed && config.theta_samples < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("theta_samples: must be >= 2, got ", config.theta_samples));
  }
  if (windowed && config.theta_samples > AdaptiveDelta::kMaxWindowSamples) {
    return absl::InvalidArgumentError(absl::StrCat("theta_samples: must be <= ",
                                                   AdaptiveDelta::kMaxWindowSamples, ", got ",
                                                   config.theta_samples));
  }
  if (!(config.t_det > 0.0) || !std::isfinite(config.t_det)) {
    return absl::InvalidArgumentError(
        absl::StrCat("t_det: must be > 0 and finite, got ", config.t_det));
  }
  if (!(config.alpha >= 0.0 && config.alpha < 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("alpha: must be in [0, 1), got ", config.alpha));
  }
  if (config.method == DeltaMethod::kFixed &&
      (!(config.fixed_delta > 0.0) || !std::isfinite(config.fixed_delta))) {
    return absl::InvalidArgumentError(
        absl::StrCat("fixed_delta: must be > 0 and finite, got ", config.fixed_delta));
  }
  if (config.guard_samples < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("guard_samples: must be >= 0, got ", config.guard_samples));
  }
  if (windowed && config.guard_samples > AdaptiveDelta::kMaxWindowSamples - config.theta_samples) {
    return absl::InvalidArgumentError(absl::StrCat(
        "guard_samples: theta_samples + guard_samples must be <= ",
        AdaptiveDelta::kMaxWindowSamples, ", got ", config.theta_samples, " + ",
        config.guard_samples));
  }
  if (!(config.floor >= 0.0) || !std::isfinite(config.floor)) {
    return absl::InvalidArgumentError(
        absl::StrCat("floor: must be >= 0 and finite, got ", config.floor));
  }
  if (config.holdoff_samples < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("holdoff_samples: must be >= 0, got ", config.holdoff_samples));
  }
  if (config.calibration_samples < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("calibration_samples: must be >= 0, got ", config.calibration_samples));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<AdaptiveDelta> AdaptiveDelta::Create(const DeltaConfig& config) {
  if (absl::Status status = Validate(config); !status.ok()) return status;
  return AdaptiveDelta(config);
}

AdaptiveDelta::AdaptiveDelta(const DeltaConfig& config)
    : config_(config),
      one_minus_alpha_(1.0 - config.alpha),
      plain_(UsesWindow(config.method) && config.guard_samples == 0 && !config.freeze_while_flagged &&
             config.calibration_samples == 0) {
  switch (config_.method) {
    case DeltaMethod::kStandardDeviation:
      mean_variance_ = *RollingMeanVariance::Create(config_.theta_samples);
      guard_ring_.assign(static_cast<size_t>(config_.guard_samples), 0.0);
      break;
    case DeltaMethod::kMaxAbs:
      max_abs_ = *RollingMaxAbs::Create(config_.theta_samples);
      guard_ring_.assign(static_cast<size_t>(config_.guard_samples), 0.0);
      break;
    case DeltaMethod::kFixed:
      break;
  }
}

int64_t AdaptiveDelta::warmup_samples() const {
  if (!UsesWindow(config_.method)) return 0;
  return config_.theta_samples + config_.guard_samples - 1;
}

void AdaptiveDelta::StepExtended(double r, bool flag_up_on_previous_sample, DeltaStep* out) {
  ++steps_;

  // Freeze while flagged (section 7.2): held on a sample after a flagged one, and for
  // holdoff_samples samples after the last of those.
  bool held = false;
  if (config_.freeze_while_flagged) {
    if (flag_up_on_previous_sample) {
      hold_remaining_ = config_.holdoff_samples;
      held = true;
    } else if (hold_remaining_ > 0) {
      --hold_remaining_;
      held = true;
    }
  }

  // The residual entering the window is the one from guard_samples Step calls ago (the guard
  // ring is empty without a guard, and for kFixed).
  bool enters = true;
  double entering = r;
  if (!guard_ring_.empty()) {
    const size_t slot = static_cast<size_t>(guard_next_);
    enters = steps_ > config_.guard_samples;
    entering = guard_ring_[slot];
    guard_ring_[slot] = r;
    guard_next_ = guard_next_ + 1 == config_.guard_samples ? 0 : guard_next_ + 1;
  }
  switch (config_.method) {
    case DeltaMethod::kStandardDeviation:
      if (enters) mean_variance_->Push(entering);
      if (!mean_variance_->full()) {
        *out = DeltaStep{kNaN, false, false, false};
        return;
      }
      break;
    case DeltaMethod::kMaxAbs:
      if (enters) max_abs_->Push(entering);
      if (!max_abs_->full()) {
        *out = DeltaStep{kNaN, false, false, false};
        return;
      }
      break;
    case DeltaMethod::kFixed:
      break;
  }

  ++ready_samples_;
  const int64_t calibration = config_.calibration_samples;
  const bool calibrating = calibration > 0 && ready_samples_ <= calibration;
  const bool calibrated = calibration > 0 && ready_samples_ > calibration;

  if (config_.method == DeltaMethod::kFixed) {
    filtered_ = config_.fixed_delta;  // no filter: alpha*x + (1-alpha)*x need not round to x
    have_filtered_ = true;
  } else if (!have_filtered_) {
    filtered_ = RawDelta();  // the filter starts at the first raw value
    have_filtered_ = true;
  } else if (!held && !calibrated) {
    // Eq. (9) / (11).
    filtered_ = config_.alpha * filtered_ + one_minus_alpha_ * RawDelta();
  }

  const bool at_floor = config_.floor > 0.0 && filtered_ < config_.floor;
  *out = DeltaStep{at_floor ? config_.floor : filtered_, true, calibrating, at_floor};
}

}  // namespace hotfire
