// A detector's residual r(t) over one recording, stored once so that every threshold candidate
// (t_det, theta, alpha, lambda, floor) can be evaluated by stepping only AdaptiveDelta and Cusum
// over it (candidate_evaluator.h) instead of re-running the residual generator.
//
// Recorded by running the detector alone in a RunMonitor with the run's arming schedule, so the
// residual, the validity of each sample and the armed state are exactly what the detector sees in
// `hotfire detect` (the delta and CUSUM of that run are ignored).
//
// Units: the residual's own SI unit (Pa, units of c, ...); times int64 ns on the recording's clock.
// Plain value type; RecordResidual is a pure function (thread-compatible).
#ifndef HOTFIRE_TUNE_RESIDUAL_SERIES_H_
#define HOTFIRE_TUNE_RESIDUAL_SERIES_H_

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/recording.h"
#include "hotfire/run_config.h"

namespace hotfire::tune {

// What the detector's delta and CUSUM do with a sample (detector.h, the order of decisions).
enum class SampleUse : uint8_t {
  kHeld = 0,         // invalid input: nothing steps, episodes neither extend nor end
  kUnavailable = 1,  // residual warming up: no delta step, no flag (but the sample is decided)
  kAvailable = 2,    // the residual steps delta, and the CUSUM when armed and delta is ready
};

struct ResidualSeries {
  std::vector<int64_t> t_ns;
  std::vector<double> residual;  // NaN unless use == kAvailable
  std::vector<SampleUse> use;
  std::vector<uint8_t> armed;  // the arming state applied on that sample (0 or 1); 0 while settling after arming

  int64_t size() const { return static_cast<int64_t>(t_ns.size()); }
};

// Runs config.detectors[detector] alone (with the arming commands for all detectors or for it)
// over `recording`, whose columns are matched to config.channels by name. Errors:
// InvalidArgumentError naming the missing column ("<source>: no column 'q' for channels[2]"), or
// the RunMonitor's own error for the detector (an UnimplementedError for kinds not built yet).
absl::StatusOr<ResidualSeries> RecordResidual(const RunConfig& config, int detector, const Recording& recording,
                                              const std::string& source_name);

}  // namespace hotfire::tune

#endif  // HOTFIRE_TUNE_RESIDUAL_SERIES_H_
