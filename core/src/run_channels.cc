#include "hotfire/run_channels.h"

#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {
namespace {

std::string Str(std::string_view s) { return std::string(s); }

// The quantity a model role needs, or kOther for any.
Quantity RequiredQuantity(ChannelRole role) {
  switch (role) {
    case ChannelRole::kInletPressure:
    case ChannelRole::kOutletPressure: return Quantity::kPressure;
    case ChannelRole::kTemperature: return Quantity::kTemperature;
    case ChannelRole::kMassFlow:  // a mass or a volume flow: checked apart
    case ChannelRole::kOther: return Quantity::kOther;
  }
  return Quantity::kOther;
}

}  // namespace

absl::StatusOr<RunChannels> RunChannels::Create(const RunConfig& config) {
  if (config.channels.empty()) return absl::InvalidArgumentError("channels: a run needs at least one channel");
  if (config.channels.size() > static_cast<size_t>(kMaxChannels)) {
    return absl::InvalidArgumentError(
        absl::StrCat("channels: at most ", kMaxChannels, " channels, got ", config.channels.size()));
  }
  if (!std::isfinite(config.ambient_pressure_pa) || config.ambient_pressure_pa < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("ambient_pressure_pa: must be finite and >= 0, got ", config.ambient_pressure_pa));
  }
  RunChannels channels;
  for (size_t i = 0; i < config.channels.size(); ++i) {
    const ChannelConfig& channel = config.channels[i];
    const std::string field = absl::StrCat("channels[", i, "]");
    if (channel.name.empty()) return absl::InvalidArgumentError(absl::StrCat(field, ".name: must not be empty"));
    if (channel.name.size() > kMaxNameLength) {
      return absl::InvalidArgumentError(
          absl::StrCat(field, ".name: at most ", kMaxNameLength, " characters, got ", channel.name.size()));
    }
    for (size_t j = 0; j < i; ++j) {
      if (config.channels[j].name == channel.name) {
        return absl::InvalidArgumentError(
            absl::StrCat(field, ".name: '", channel.name, "' is already the name of channels[", j, "]"));
      }
    }
    absl::StatusOr<UnitConversion> conversion = ParseUnit(channel.unit);
    if (!conversion.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".unit: ", conversion.status().message()));
    }
    const Quantity required = RequiredQuantity(channel.role);
    const bool flow_ok = conversion->quantity == Quantity::kMassFlow || conversion->quantity == Quantity::kVolumeFlow;
    if ((required != Quantity::kOther && conversion->quantity != required) ||
        (channel.role == ChannelRole::kMassFlow && !flow_ok)) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ".unit: '", channel.unit, "' is a ", Str(QuantityName(conversion->quantity)),
          " unit, but the channel's role needs a ",
          channel.role == ChannelRole::kMassFlow ? "mass or volume flow" : Str(QuantityName(required))));
    }
    if (channel.gauge) {
      if (conversion->quantity != Quantity::kPressure) {
        return absl::InvalidArgumentError(absl::StrCat(field, ".gauge: only a pressure can be gauge, unit is '",
                                                       channel.unit, "'"));
      }
      conversion->offset += config.ambient_pressure_pa;
    }
    channels.channels_.push_back(channel);
    channels.conversions_.push_back(*conversion);
    channels.identity_ = channels.identity_ && conversion->scale == 1.0 && conversion->offset == 0.0;
  }
  return channels;
}

absl::StatusOr<int> RunChannels::Find(std::string_view name, std::string_view field, Quantity quantity) const {
  for (int i = 0; i < size(); ++i) {
    if (channels_[i].name != name) continue;
    if (quantity != Quantity::kOther && conversions_[i].quantity != quantity) {
      return absl::InvalidArgumentError(absl::StrCat(
          Str(field), ": channel '", Str(name), "' measures ", Str(QuantityName(conversions_[i].quantity)),
          " (unit '", channels_[i].unit, "'), a ", Str(QuantityName(quantity)), " is needed"));
    }
    return i;
  }
  std::string names;
  for (const ChannelConfig& c : channels_) absl::StrAppend(&names, names.empty() ? "" : ", ", c.name);
  if (name.empty()) return absl::InvalidArgumentError(absl::StrCat(Str(field), ": a channel name is required"));
  return absl::InvalidArgumentError(
      absl::StrCat(Str(field), ": no channel named '", Str(name), "' (channels: ", names, ")"));
}

absl::StatusOr<int> RunChannels::FindFlow(std::string_view name, std::string_view field) const {
  absl::StatusOr<int> index = Find(name, field, Quantity::kOther);
  if (!index.ok()) return index;
  const Quantity q = conversions_[*index].quantity;
  if (q != Quantity::kMassFlow && q != Quantity::kVolumeFlow) {
    return absl::InvalidArgumentError(absl::StrCat(Str(field), ": channel '", Str(name), "' measures ",
                                                   Str(QuantityName(q)), ", a mass or volume flow is needed"));
  }
  return index;
}

}  // namespace hotfire
