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
