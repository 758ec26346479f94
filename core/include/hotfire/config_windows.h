// The windows of a run configuration, listed in one place: each one's field path, its length in
// samples and the memory the engine holds for it. What bounds them reads this list: hotfired
// checks every window against its max_theta_samples quota (server/src/session.cc), `hotfire
// detect` the total memory against --max_window_memory_mb (CheckWindowMemory), both before
// RunMonitor::Create allocates anything.
//
// Memory per window sample is 8 bytes (one double in a ring) for the windows that keep samples:
// the delta window theta and its guard (standard-deviation or max-abs method), and a residual's
// reference window. Measured: one RLS detector with theta = 10^7 raises detect's peak RSS by
// 78 MiB (8.2 bytes a sample). The other windows (reference and calibration skips, holdoff,
// calibration, coincidence, maximum hold) are counters and hold nothing.
//
// Pure functions of the configuration (after seconds -> samples): thread-compatible.
#ifndef HOTFIRE_CONFIG_WINDOWS_H_
#define HOTFIRE_CONFIG_WINDOWS_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "hotfire/run_config.h"

namespace hotfire {

inline constexpr int64_t kWindowBytesPerSample = 8;
// The default bound of `hotfire detect --max_window_memory_mb` (and of `hotfire config check`).
inline constexpr int64_t kDefaultMaxWindowBytes = int64_t{1024} << 20;

struct ConfigWindow {
  int detector = 0;    // index in RunConfig::detectors
  std::string field;   // "detectors[2].delta.theta", as the configuration's error messages name it
  int64_t samples = 0;
  int64_t bytes = 0;   // memory held for it; 0 for a counter
};

// Every window of every detector, in configuration order; within a detector: reference window
// and skip, multivariate calibration and skip, group coincidence, hold maximum, then (for the
// kinds with a CUSUM) delta theta, guard, holdoff, calibration.
std::vector<ConfigWindow> ListWindows(const RunConfig& config);

// InvalidArgumentError when the windows together would hold more than `max_bytes`, naming the
// total, the limit (as `limit_name`, e.g. "--max_window_memory_mb"), and the largest window with
// its detector, field, samples and memory, so the person knows what to shorten.
absl::Status CheckWindowMemory(const RunConfig& config, int64_t max_bytes, std::string_view limit_name);

}  // namespace hotfire

#endif  // HOTFIRE_CONFIG_WINDOWS_H_
