#include "hotfire/reference_mean.h"

#include <limits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {

absl::StatusOr<ReferenceMean> ReferenceMean::Create(const ReferenceConfig& config) {
  if (config.reference_samples < 1 || config.reference_samples > kMaxReferenceSamples) {
    return absl::InvalidArgumentError(absl::StrCat("reference_samples: must be in [1, ", kMaxReferenceSamples,
                                                   "], got ", config.reference_samples));
  }
  if (config.reference_skip_samples < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("reference_skip_samples: must be >= 0, got ", config.reference_skip_samples));
  }
  absl::StatusOr<RollingMean> window = RollingMean::Create(config.reference_samples);
  if (!window.ok()) return window.status();
  return ReferenceMean(config, *std::move(window));
}

double ReferenceMean::StepCalibration(double x) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  if (calibrated_) return frozen_;
  if (skipped_ < config_.reference_skip_samples) {
    ++skipped_;
    return kNaN;
  }
  window_.Push(x);
  if (window_.full()) {
    frozen_ = window_.Mean();
    calibrated_ = true;
  }
  return kNaN;  // the sample that completes the calibration is still part of it
}

}  // namespace hotfire
