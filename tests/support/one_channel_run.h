// The smallest runs the core's detector tests step: one channel "x" (no unit, no role) and one
// detector, and the passthrough detector with a fixed delta whose sums a test can write out by
// hand (r = x; S1 = max(S1 + r - delta, 0); a flag when S > lambda * delta). One place for what
// the arming, hold, variance-guard and trend tests each built in full.
#ifndef HOTFIRE_TESTS_SUPPORT_ONE_CHANNEL_RUN_H_
#define HOTFIRE_TESTS_SUPPORT_ONE_CHANNEL_RUN_H_

#include <string>
#include <utility>

#include "hotfire/run_config.h"

namespace hotfire::testing {

// A run `run_id` of the channel "x" and `detector`, armed throughout (add arming commands to it).
inline RunConfig OneChannelRun(std::string run_id, DetectorConfig detector) {
  RunConfig config;
  config.run_id = std::move(run_id);
  config.channels = {{"x", "", false, ChannelRole::kOther}};
  config.detectors = {std::move(detector)};
  return config;
}

// Detector "pass": r = x, delta fixed at `delta` (ready at once), decision threshold lambda * delta.
inline DetectorConfig FixedDeltaPassthrough(double delta, double lambda) {
  DetectorConfig d;
  d.name = "pass";
  d.kind = PassthroughResidualConfig{"x"};
  d.delta.method = DeltaMethod::kFixed;
  d.delta.fixed_delta = delta;
  d.cusum.lambda = lambda;
  return d;
}

}  // namespace hotfire::testing

#endif  // HOTFIRE_TESTS_SUPPORT_ONE_CHANNEL_RUN_H_
