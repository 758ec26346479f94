// ArmingLog: the arming commands of a run, configured and live (Arm from the stream), and the
// effective configuration that reproduces them offline (RunExport.effective_config).
//
// A live arm takes effect on the next valid sample the detectors step (RunMonitor applies
// SetArmed before it). Once that sample is known, the arm is resolved: given the time t (s) of
// an ArmingCommand that `hotfire detect` applies at exactly that sample, i.e. t_a < t <= t_b
// where t_a is the last valid sample before (ns) and t_b the sample itself, and t at or before
// every configured command also due at t_b (those are applied after the live one; at an equal
// time the export lists the live one first and RunMonitor's sort is stable). t is the midpoint
// of (t_a, bound] rounded up; with no sample before, half a nominal sample period before the
// bound. An arm no valid sample followed (the run ended first) had no effect and is left out.
//
// Value type; not thread-safe (the session's mutex guards it).
#ifndef HOTFIRE_SERVER_ARMING_LOG_H_
#define HOTFIRE_SERVER_ARMING_LOG_H_

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hotfire/run_config.h"
#include "hotfire/v1/run_config.pb.h"

namespace hotfire::server {

// What RunConfigFromProto does to ArmingCommand.t_s (run_config_proto.cc): round(t_s * 1e9) ns.
int64_t ArmingSecondsToNs(double seconds);

class ArmingLog {
 public:
  // `configured`: the core configuration's arming commands (RunConfig::arming, ns);
  // `sample_rate_hz` > 0: the nominal rate, for an arm before the first sample.
  ArmingLog(std::vector<ArmingCommand> configured, double sample_rate_hz);

  // A live arm accepted now (detector empty: every detector), pending until Resolve.
  void Add(std::string detector, bool armed);
  bool has_pending() const { return first_pending_ < live_.size(); }
  // The pending arms took effect on the valid sample at `t_b` (ns); `t_a` is the valid sample
  // before it, if any.
  void Resolve(int64_t t_b, std::optional<int64_t> t_a);

  // `configured` (the request's configuration) with its arming replaced by the configured and
  // the resolved live commands, in time order.
  v1::RunConfig EffectiveConfig(const v1::RunConfig& configured) const;

  struct LiveArm {
    std::string detector;  // empty: every detector
    bool armed = true;
    bool resolved = false;
    double t_s = 0;  // resolved: the ArmingCommand time that reproduces it
  };
  const std::vector<LiveArm>& live() const { return live_; }

 private:
  const std::vector<ArmingCommand> configured_;
  const double sample_rate_hz_;
  std::vector<LiveArm> live_;
  size_t first_pending_ = 0;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_ARMING_LOG_H_
