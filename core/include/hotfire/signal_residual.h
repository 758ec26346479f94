// Signal residual on any channel: r(t) = value(t) - reference(t), the reference being the
// channel's rolling or calibration mean (reference_mean.h). The baseline model-free residual.
// Also PassthroughResidual: a residual computed by the client and sent as a channel, r = value.
// Value types, not thread-safe; Step touches only *this and never allocates.
#ifndef HOTFIRE_SIGNAL_RESIDUAL_H_
#define HOTFIRE_SIGNAL_RESIDUAL_H_

#include <cmath>
#include <string_view>
#include <utility>

#include "absl/status/statusor.h"
#include "hotfire/reference_mean.h"
#include "hotfire/residual_generator.h"
#include "hotfire/run_channels.h"
#include "hotfire/run_config.h"

namespace hotfire {

class SignalResidual {
 public:
  // `field` is the config path of this residual ("detectors[0].signal") for error messages.
  static absl::StatusOr<SignalResidual> Create(const SignalResidualConfig& config, const RunChannels& channels,
                                               std::string_view field);
  // Inline: the per-sample path of every signal detector.
  // `learn`: false while the detector holds a fault; the reference then does not take the value in.
  ResidualSample Step(const SampleView& sample, bool learn) {
    ResidualSample out;
    const double value = sample.si[channel_];
    out.fault = FiniteFault(value);
    if (out.fault != InputFault::kNone) return out;
    out.estimate = reference_.Step(value, learn);
    out.available = !std::isnan(out.estimate);
    if (out.available) out.residual = value - out.estimate;
    return out;
  }
  FlagNames flag_names() const { return names_; }

 private:
  SignalResidual(int channel, ReferenceMean reference, FlagNames names)
      : channel_(channel), reference_(std::move(reference)), names_(std::move(names)) {}
  int channel_;
  ReferenceMean reference_;
  FlagNames names_;
};

class PassthroughResidual {
 public:
  static absl::StatusOr<PassthroughResidual> Create(const PassthroughResidualConfig& config,
                                                    const RunChannels& channels, std::string_view field);
  ResidualSample Step(const SampleView& sample, bool /*learn: nothing is learned*/) const {
    ResidualSample out;
    const double value = sample.si[channel_];
    out.fault = FiniteFault(value);
    if (out.fault != InputFault::kNone) return out;
    out.available = true;
    out.residual = value;
    return out;
  }
  FlagNames flag_names() const { return {"residual_high", "residual_low"}; }

 private:
  explicit PassthroughResidual(int channel) : channel_(channel) {}
  int channel_;
};

}  // namespace hotfire

#endif  // HOTFIRE_SIGNAL_RESIDUAL_H_
