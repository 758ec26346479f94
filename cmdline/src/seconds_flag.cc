#include "hotfire/cmdline/seconds_flag.h"

#include <cmath>

#include "absl/strings/str_format.h"

namespace hotfire::cmdline {

absl::StatusOr<absl::Duration> SecondsFlag(std::string_view flag, double seconds, double min_seconds,
                                           Infinity infinity) {
  const bool allow_inf = infinity == Infinity::kAllowed;
  if (std::isnan(seconds) || seconds < min_seconds || (std::isinf(seconds) && !allow_inf)) {
    return absl::InvalidArgumentError(absl::StrFormat("--%s: must be a number of seconds >= %g%s, got %g", flag,
                                                      min_seconds, allow_inf ? " (or inf: never)" : "", seconds));
  }
  if (std::isinf(seconds)) return absl::InfiniteDuration();
  return absl::Seconds(seconds);
}

}  // namespace hotfire::cmdline
