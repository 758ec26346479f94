#include "hotfire/reference_trend.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {

absl::StatusOr<ReferenceTrend> ReferenceTrend::Create(int64_t trend_samples) {
  if (trend_samples < 1 || trend_samples > kMaxTrendSamples) {
    return absl::InvalidArgumentError(
        absl::StrCat("must be in [1, ", kMaxTrendSamples, "] samples, got ", trend_samples));
  }
  return ReferenceTrend(trend_samples);
}

}  // namespace hotfire
