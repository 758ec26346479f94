// The reference a residual is measured from: the mean of a signal over a window (ReferenceConfig).
//
// kRollingMean: the mean of the `reference_samples` values that PRECEDE the current one, so a
// sample never contributes to its own reference (the paper's "average over the latest time
// interval"). kCalibrationMean: the mean of the first `reference_samples` values after skipping
// `reference_skip_samples`, then frozen.
// Until the window has filled there is no reference (NaN), and the residual is in warm-up.
// Step(x, learn = false) returns the reference without taking x in: what a detector does while it
// holds a fault (FaultHoldConfig), so that the reference does not learn the fault.
// O(1) per value whatever the window (RollingMean). Value type, not thread-safe.
#ifndef HOTFIRE_REFERENCE_MEAN_H_
#define HOTFIRE_REFERENCE_MEAN_H_

#include <cstdint>
#include <limits>
#include <utility>

#include "absl/status/statusor.h"
#include "hotfire/run_config.h"
#include "hotfire/window_stats.h"

namespace hotfire {

class ReferenceMean {
 public:
  // reference_samples in [1, kMaxReferenceSamples], reference_skip_samples >= 0. Messages are
  // "<field>: ..." relative to ReferenceConfig.
  static constexpr int64_t kMaxReferenceSamples = 10'000'000;
  static absl::StatusOr<ReferenceMean> Create(const ReferenceConfig& config);

  // Returns the reference for `x` (NaN while not ready), then takes `x` into account unless
  // `learn` is false. A calibration mean ignores `learn` until it is calibrated (no detector
  // flags before: its residual is not available yet) and never learns after.
  // Inline: it is on every signal residual's per-sample path.
  double Step(double x, bool learn = true) {
    if (config_.kind != ReferenceKind::kRollingMean) return StepCalibration(x);
    const double reference = window_.full() ? window_.Mean() : std::numeric_limits<double>::quiet_NaN();
    if (learn) window_.Push(x);
    return reference;
  }

 private:
  ReferenceMean(const ReferenceConfig& config, RollingMean window)
      : config_(config), window_(std::move(window)) {}
  double StepCalibration(double x);  // kCalibrationMean

  ReferenceConfig config_;
  RollingMean window_;  // kRollingMean: the preceding values; kCalibrationMean: the calibration values
  int64_t skipped_ = 0;
  double frozen_ = 0.0;
  bool calibrated_ = false;
};

}  // namespace hotfire

#endif  // HOTFIRE_REFERENCE_MEAN_H_
