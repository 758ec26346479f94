#include "hotfire/signal_residual.h"

#include <cmath>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {

absl::StatusOr<SignalResidual> SignalResidual::Create(const SignalResidualConfig& config,
                                                      const RunChannels& channels, std::string_view field) {
  const std::string path(field);
  absl::StatusOr<int> channel = channels.Find(config.channel, path + ".channel", Quantity::kOther);
  if (!channel.ok()) return channel.status();
  absl::StatusOr<ReferenceMean> reference = ReferenceMean::Create(config.reference);
  if (!reference.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".reference.", reference.status().message()));
  }
  FlagNames names{config.channel + "_above_reference", config.channel + "_below_reference"};
  return SignalResidual(*channel, *std::move(reference), std::move(names));
}

absl::StatusOr<PassthroughResidual> PassthroughResidual::Create(const PassthroughResidualConfig& config,
                                                                const RunChannels& channels,
                                                                std::string_view field) {
  absl::StatusOr<int> channel = channels.Find(config.channel, std::string(field) + ".channel", Quantity::kOther);
  if (!channel.ok()) return channel.status();
  return PassthroughResidual(*channel);
}

}  // namespace hotfire
