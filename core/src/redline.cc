#include "hotfire/redline.h"

#include <cmath>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {

absl::StatusOr<Redline> Redline::Create(const RedlineConfig& config, const RunChannels& channels,
                                        std::string_view field) {
  const std::string path(field);
  absl::StatusOr<int> channel = channels.Find(config.channel, path + ".channel", Quantity::kOther);
  if (!channel.ok()) return channel.status();
  const bool has_low = !std::isnan(config.low);
  const bool has_high = !std::isnan(config.high);
  if (!has_low && !has_high) return absl::InvalidArgumentError(absl::StrCat(path, ": set low, high or both"));
  if ((has_low && std::isinf(config.low)) || (has_high && std::isinf(config.high))) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": limits must be finite"));
  }
  if (has_low && has_high && !(config.low < config.high)) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".low: must be below high, got low ", config.low, " and high ", config.high));
  }
  const UnitConversion& unit = channels.conversion(*channel);
  const double nan = std::nan("");
  return Redline(*channel, has_low ? unit.ToSi(config.low) : nan, has_high ? unit.ToSi(config.high) : nan,
                 FlagNames{config.channel + "_above_high_limit", config.channel + "_below_low_limit"});
}

RedlineStep Redline::Step(const SampleView& sample) const {
  RedlineStep out;
  out.value = sample.si[channel_];
  out.fault = FiniteFault(out.value);
  if (out.fault != InputFault::kNone) return out;
  out.above_high = out.value > high_si_;  // false when the limit is NaN
  out.below_low = out.value < low_si_;
  return out;
}

}  // namespace hotfire
