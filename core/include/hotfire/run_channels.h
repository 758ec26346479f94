// The channels of a run, validated, with their conversion to SI: the lookup detectors use to turn
// channel names into indices at creation time.
//
// Validation (once, at creation): names non-empty, at most 64 characters, unique; units known
// (units.h); a model role agrees with the unit's quantity (pressures for P1/P2, a mass or volume
// flow for q, a temperature for temperature); `gauge` only on pressures.
// Immutable after creation; thread-safe to read.
#ifndef HOTFIRE_RUN_CHANNELS_H_
#define HOTFIRE_RUN_CHANNELS_H_

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/run_config.h"
#include "hotfire/units.h"

namespace hotfire {

class RunChannels {
 public:
  static constexpr int kMaxChannels = 256;
  static constexpr size_t kMaxNameLength = 64;

  // Errors name the field: "channels[2].unit: unknown unit 'bars' (accepted: ...)".
  static absl::StatusOr<RunChannels> Create(const RunConfig& config);

  int size() const { return static_cast<int>(channels_.size()); }
  const ChannelConfig& channel(int index) const { return channels_[index]; }
  const UnitConversion& conversion(int index) const { return conversions_[index]; }

  // The index of channel `name`, which must measure `quantity` (kOther: any quantity).
  // `field` is the path of the referring field, used in the error:
  // "detectors[0].rls.mass_flow: no channel named 'q2' (channels: p_in, p_out, q)".
  absl::StatusOr<int> Find(std::string_view name, std::string_view field, Quantity quantity) const;
  // Like Find for a flow: a mass flow or a volume flow.
  absl::StatusOr<int> FindFlow(std::string_view name, std::string_view field) const;

  // Converts one sample of raw values (in channel units, channel order) to SI, gauge pressures
  // made absolute. `si` must have size() elements. Inline: once per sample.
  void ToSi(std::span<const double> raw, std::span<double> si) const {
    const double* in = raw.data();
    double* out = si.data();
    if (identity_) {
      // Every channel already in SI (scale 1, offset 0: Pa, kg/s, K): value * 1 + 0 == value + 0
      // for every double (-0 becomes +0 either way), the same bits with one multiplication fewer.
      for (size_t c = 0; c < conversions_.size(); ++c) *out++ = *in++ + 0.0;
      return;
    }
    for (const UnitConversion& conversion : conversions_) *out++ = conversion.ToSi(*in++);
  }

 private:
  RunChannels() = default;

  std::vector<ChannelConfig> channels_;
  std::vector<UnitConversion> conversions_;  // gauge pressures have the ambient folded into offset
  bool identity_ = true;                     // every conversion is scale 1, offset 0
};

}  // namespace hotfire

#endif  // HOTFIRE_RUN_CHANNELS_H_
