#include "hotfire/cusum.h"

#include <algorithm>
#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {

absl::StatusOr<Cusum> Cusum::Create(const CusumConfig& config) {
  if (!(config.lambda > 0.0) || !std::isfinite(config.lambda)) {
    return absl::InvalidArgumentError(
        absl::StrCat("lambda: must be > 0 and finite, got ", config.lambda));
  }
  if (!(config.sum_cap == 0.0 || (config.sum_cap >= 1.0 && config.sum_cap <= 1e6))) {
    return absl::InvalidArgumentError(
        absl::StrCat("sum_cap: must be 0 (no cap) or in [1, 1e6], got ", config.sum_cap));
  }
  if (!(config.target_false_alarms_per_hour >= 0.0) || !std::isfinite(config.target_false_alarms_per_hour)) {
    return absl::InvalidArgumentError(absl::StrCat("target_false_alarms_per_hour: must be >= 0 and finite, got ",
                                                   config.target_false_alarms_per_hour));
  }
  if (config.variance_guard_samples < 0 || config.variance_guard_samples > kMaxVarianceGuardSamples) {
    return absl::InvalidArgumentError(absl::StrCat("variance_guard_samples: must be in [0, ", kMaxVarianceGuardSamples,
                                                   "], got ", config.variance_guard_samples));
  }
  if (config.episode_merge_gap_ns < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("episode_merge_gap_ns: must be >= 0, got ", config.episode_merge_gap_ns));
  }
  return Cusum(config);
}

void Cusum::Reset() {
  s1_ = 0.0;
  s2_ = 0.0;
  above1_ = above2_ = 0;
  quiet1_ = quiet2_ = config_.variance_guard_samples;
}

CusumStep Cusum::StepExtended(double s1, double s2, double threshold) {
  if (config_.sum_cap > 0.0) {
    const double cap = config_.sum_cap * threshold;
    s1 = s1 < cap ? s1 : cap;
    s2 = s2 < cap ? s2 : cap;
  }
  bool flag_s1 = s1 > threshold;
  bool flag_s2 = s2 > threshold;
  bool variance_change = false;
  if (config_.variance_guard_samples > 0) GuardFlags(s1, s2, threshold, &flag_s1, &flag_s2, &variance_change);
  s1_ = s1;
  s2_ = s2;
  if ((flag_s1 || flag_s2) && config_.restart_after_detection) {
    if (flag_s1) s1_ = 0.0;
    if (flag_s2) s2_ = 0.0;
  }
  return CusumStep{s1, s2, flag_s1, flag_s2, variance_change};
}

void Cusum::GuardFlags(double s1, double s2, double threshold, bool* flag_s1, bool* flag_s2,
                       bool* variance_change) {
  const int64_t w = config_.variance_guard_samples;
  const double half = 0.5 * threshold;
  above1_ = *flag_s1 ? std::min(above1_ + 1, w) : 0;
  above2_ = *flag_s2 ? std::min(above2_ + 1, w) : 0;
  quiet1_ = s1 > half ? 0 : std::min(quiet1_ + 1, w);
  quiet2_ = s2 > half ? 0 : std::min(quiet2_ + 1, w);
  *flag_s1 = above1_ >= w && quiet2_ >= w;
  *flag_s2 = above2_ >= w && quiet1_ >= w;
  *variance_change = quiet1_ < w && quiet2_ < w;
}

}  // namespace hotfire
