#include "hotfire/server/arming_log.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <tuple>
#include <utility>

namespace hotfire::server {
namespace {

// Seconds that ArmingSecondsToNs converts to a time in [lo, hi] ns (lo <= target <= hi): starts
// from target / 1e9 and steps one ulp at a time towards the interval if rounding moved it out.
// Below 2^51 ns (26 days) the first guess is always exact; on an epoch clock the interval must
// hold a representable double (about 0.25 us wide in 2024), which a half sample period does.
double SecondsConvertingInto(int64_t target, int64_t lo, int64_t hi) {
  double seconds = static_cast<double>(target) / 1e9;
  for (int i = 0; i < 256; ++i) {
    const int64_t ns = ArmingSecondsToNs(seconds);
    if (ns < lo) {
      seconds = std::nextafter(seconds, HUGE_VAL);
    } else if (ns > hi) {
      seconds = std::nextafter(seconds, -HUGE_VAL);
    } else {
      break;
    }
  }
  return seconds;
}

}  // namespace

int64_t ArmingSecondsToNs(double seconds) { return static_cast<int64_t>(std::round(seconds * 1e9)); }

ArmingLog::ArmingLog(std::vector<ArmingCommand> configured, double sample_rate_hz)
    : configured_(std::move(configured)), sample_rate_hz_(sample_rate_hz) {}

void ArmingLog::Add(std::string detector, bool armed) {
  live_.push_back(LiveArm{std::move(detector), armed, false, 0});
}

void ArmingLog::Resolve(int64_t t_b, std::optional<int64_t> t_a) {
  int64_t bound = t_b;
  for (const ArmingCommand& command : configured_) {
    if ((!t_a || command.t_ns > *t_a) && command.t_ns <= t_b) bound = std::min(bound, command.t_ns);
  }
  int64_t target = 0;
  int64_t lo = 0;
  if (t_a) {
    target = *t_a + (bound - *t_a + 1) / 2;
    lo = *t_a + 1;
  } else {
    const int64_t half_period = std::max<int64_t>(1, std::llround(0.5e9 / sample_rate_hz_));
    target = bound - half_period;
    lo = INT64_MIN / 2;
  }
  const double t_s = SecondsConvertingInto(target, lo, bound);
  for (size_t i = first_pending_; i < live_.size(); ++i) {
    live_[i].resolved = true;
    live_[i].t_s = t_s;
  }
  first_pending_ = live_.size();
}

v1::RunConfig ArmingLog::EffectiveConfig(const v1::RunConfig& configured) const {
  v1::RunConfig effective = configured;
  effective.clear_arming();
  struct Item {
    int64_t ns;
    int live;  // 0 before 1: a live command precedes the configured ones at the same time
    size_t index;
  };
  std::vector<Item> items;
  for (size_t i = 0; i < configured_.size(); ++i) items.push_back({configured_[i].t_ns, 1, i});
  for (size_t i = 0; i < live_.size(); ++i) {
    if (live_[i].resolved) items.push_back({ArmingSecondsToNs(live_[i].t_s), 0, i});
  }
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    return std::tie(a.ns, a.live, a.index) < std::tie(b.ns, b.live, b.index);
  });
  for (const Item& item : items) {
    if (item.live == 1) {
      *effective.add_arming() = configured.arming(static_cast<int>(item.index));
    } else {
      v1::ArmingCommand* command = effective.add_arming();
      command->set_t_s(live_[item.index].t_s);
      command->set_detector(live_[item.index].detector);
      command->set_armed(live_[item.index].armed);
    }
  }
  return effective;
}

}  // namespace hotfire::server
