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

CusumStep Cusum::Step(double r, double delta) {
  if (!std::isfinite(r) || !std::isfinite(delta)) return CusumStep{s1_, s2_, false, false};
  // Eq. (7) of the paper.
  const double up = s1_ + r - delta;
  const double down = s2_ - r - delta;
  const double s1 = up > 0.0 ? up : 0.0;
  const double s2 = down > 0.0 ? down : 0.0;
  const double threshold = config_.lambda * delta;
  const bool flag_s1 = s1 > threshold;
  const bool flag_s2 = s2 > threshold;
  const bool restart = config_.restart_after_detection;
  s1_ = restart && flag_s1 ? 0.0 : s1;
  s2_ = restart && flag_s2 ? 0.0 : s2;
  return CusumStep{s1, s2, flag_s1, flag_s2};
}

void Cusum::Reset() {
  s1_ = 0.0;
  s2_ = 0.0;
}

}  // namespace hotfire
