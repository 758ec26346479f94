// A redline: fixed low/high limits on one channel, the way test benches monitor today. Hotfire
// runs it beside the model-based detectors as the baseline every comparison includes.
// flag_s1: value above the high limit; flag_s2: value below the low limit. Limits are configured
// in the channel's unit and converted to SI once. Value type; Step never allocates.
#ifndef HOTFIRE_REDLINE_H_
#define HOTFIRE_REDLINE_H_

#include <string_view>

#include "absl/status/statusor.h"
#include "hotfire/residual_generator.h"
#include "hotfire/run_channels.h"
#include "hotfire/run_config.h"

namespace hotfire {

struct RedlineStep {
  InputFault fault = InputFault::kNone;
  double value = ResidualSample::kNaN;  // SI
  bool above_high = false;
  bool below_low = false;
};

class Redline {
 public:
  // At least one limit; low < high when both are set.
  static absl::StatusOr<Redline> Create(const RedlineConfig& config, const RunChannels& channels,
                                        std::string_view field);
  RedlineStep Step(const SampleView& sample) const;
  FlagNames flag_names() const { return names_; }

 private:
  Redline(int channel, double low_si, double high_si, FlagNames names)
      : channel_(channel), low_si_(low_si), high_si_(high_si), names_(std::move(names)) {}
  int channel_;
  double low_si_;   // NaN: no low limit
  double high_si_;  // NaN: no high limit
  FlagNames names_;
};

}  // namespace hotfire

#endif  // HOTFIRE_REDLINE_H_
