#include "hotfire/cusum.h"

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
  if (config.episode_merge_gap_ns < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("episode_merge_gap_ns: must be >= 0, got ", config.episode_merge_gap_ns));
  }
  return Cusum(config);
}

void Cusum::Reset() {
  s1_ = 0.0;
  s2_ = 0.0;
}

}  // namespace hotfire
