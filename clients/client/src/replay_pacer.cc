#include "hotfire/client/replay_pacer.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace hotfire::client {

void SystemClock::SleepUntil(absl::Time when) {
  const absl::Duration d = when - absl::Now();
  if (d > absl::ZeroDuration()) absl::SleepFor(d);
}

absl::StatusOr<ReplayPacer> ReplayPacer::Create(double speed, int64_t t_first_ns, Clock* clock) {
  if (!std::isfinite(speed) || speed < 0) {
    return absl::InvalidArgumentError(absl::StrCat("speed: must be >= 0 and finite, got ", speed));
  }
  return ReplayPacer(speed, t_first_ns, clock, clock->Now());
}

absl::Time ReplayPacer::DueTime(int64_t t_ns) const {
  if (speed_ == 0) return absl::InfinitePast();
  // (t - t_first) / speed in ns; exact for speed 1 (integer ns), rounded to the nearest ns otherwise.
  const int64_t offset = t_ns - t_first_ns_;
  if (speed_ == 1.0) return start_ + absl::Nanoseconds(offset);
  return start_ + absl::Nanoseconds(std::llround(static_cast<double>(offset) / speed_));
}

absl::Duration ReplayPacer::WaitFor(int64_t t_ns) {
  const absl::Time due = DueTime(t_ns);
  const absl::Time now = clock_->Now();
  if (due <= now) return speed_ == 0 ? absl::ZeroDuration() : now - due;
  clock_->SleepUntil(due);
  return absl::ZeroDuration();
}

}  // namespace hotfire::client
