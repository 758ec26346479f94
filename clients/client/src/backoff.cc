#include "hotfire/client/backoff.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace hotfire::client {

absl::StatusOr<Backoff> Backoff::Create(const BackoffOptions& options) {
  if (options.initial <= absl::ZeroDuration()) {
    return absl::InvalidArgumentError(absl::StrCat("backoff.initial: must be > 0, got ", absl::FormatDuration(options.initial)));
  }
  if (options.max < options.initial) {
    return absl::InvalidArgumentError(absl::StrCat("backoff.max: must be >= initial (", absl::FormatDuration(options.initial),
                                                   "), got ", absl::FormatDuration(options.max)));
  }
  if (!(options.multiplier >= 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("backoff.multiplier: must be >= 1, got ", options.multiplier));
  }
  if (options.give_up_after < absl::ZeroDuration()) {
    return absl::InvalidArgumentError(
        absl::StrCat("backoff.give_up_after: must be >= 0, got ", absl::FormatDuration(options.give_up_after)));
  }
  return Backoff(options);
}

absl::Duration Backoff::NextDelay(absl::Time now) {
  if (failures_ == 0) {
    first_failure_ = now;
    next_ = options_.initial;
  }
  ++failures_;
  if (now - first_failure_ > options_.give_up_after) return absl::InfiniteDuration();
  const absl::Duration delay = next_;
  next_ = std::min(options_.max, next_ * options_.multiplier);
  return delay;
}

void Backoff::Reset() {
  failures_ = 0;
  first_failure_ = absl::InfinitePast();
}

}  // namespace hotfire::client
