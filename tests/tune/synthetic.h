// Synthetic fault-free data for the tune tests: a run configuration with channels "x" and "y"
// (Pa), a signal detector on x and a passthrough on y, and a recording of AR(1) Gaussian noise, seeded (std::mt19937_64
// + Box-Muller), with optional non-finite samples.
#ifndef HOTFIRE_TESTS_TUNE_SYNTHETIC_H_
#define HOTFIRE_TESTS_TUNE_SYNTHETIC_H_

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "hotfire/recording.h"
#include "hotfire/run_config.h"

namespace hotfire::tune::testing_support {

class Gaussian {
 public:
  explicit Gaussian(uint64_t seed) : engine_(seed) {}
  double Next() {
    const double u1 = (static_cast<double>(engine_() >> 11) + 1.0) * 0x1.0p-53;
    const double u2 = static_cast<double>(engine_() >> 11) * 0x1.0p-53;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  std::mt19937_64 engine_;
};

// n samples at 1 kHz: x = 5e5 + 100 * AR(1)(phi) Pa (a level, for signal residuals) and y = 100 *
// another AR(1)(phi) Pa (zero-mean, for passthrough); every `nan_every`-th sample NaN (0: none).
inline Recording NoiseRecording(int64_t n, double phi, uint64_t seed, int64_t nan_every = 0) {
  Recording r;
  r.channel_names = {"x", "y"};
  r.columns.resize(2);
  Gaussian g(seed);
  double x = 0.0, y = 0.0;
  const double innovation = std::sqrt(1.0 - phi * phi);  // unit marginal variance
  for (int64_t i = 0; i < n; ++i) {
    x = phi * x + innovation * g.Next();
    y = phi * y + innovation * g.Next();
    const bool hole = nan_every > 0 && i % nan_every == nan_every - 1;
    r.time_ns.push_back(i * 1'000'000);
    r.columns[0].push_back(hole ? NAN : 5e5 + 100.0 * x);
    r.columns[1].push_back(hole ? NAN : 100.0 * y);
  }
  return r;
}

inline RunConfig SignalConfig(int64_t reference_samples = 100) {
  RunConfig config;
  config.run_id = "synthetic";
  config.sample_rate_hz = 1000.0;
  config.channels = {{"x", "Pa", false, ChannelRole::kOther}, {"y", "Pa", false, ChannelRole::kOther}};
  DetectorConfig signal;
  signal.name = "x_signal";
  SignalResidualConfig kind;
  kind.channel = "x";
  kind.reference.reference_samples = reference_samples;
  signal.kind = kind;
  config.detectors.push_back(signal);
  DetectorConfig passthrough;
  passthrough.name = "x_pass";
  passthrough.kind = PassthroughResidualConfig{"y"};
  config.detectors.push_back(passthrough);
  return config;
}

}  // namespace hotfire::tune::testing_support

#endif  // HOTFIRE_TESTS_TUNE_SYNTHETIC_H_
