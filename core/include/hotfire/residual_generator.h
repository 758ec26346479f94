// What every residual generator (signal, passthrough, RLS, EKF) takes and gives, one sample at a
// time. A residual generator turns a sample's channel values into a residual r(t) for the CUSUM
// test of Eq. (7): a signal minus its reference, c_hat minus its reference (Eq. 5), or the Kalman
// filter's prediction minus the measurement (Eq. 6).
// Plain value types.
#ifndef HOTFIRE_RESIDUAL_GENERATOR_H_
#define HOTFIRE_RESIDUAL_GENERATOR_H_

#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <string>

#include "hotfire/detector_output.h"

namespace hotfire {

// One sample as detectors see it: SI values (gauge pressures made absolute), channel order.
struct SampleView {
  int64_t t_ns = 0;
  double dt_s = 0.0;  // seconds since the previous sample (> 0); the nominal period on the first
  std::span<const double> si;
  // This sample's outputs of the run's detectors, in run order: the entries before the detector
  // being stepped are final (what a group detector reads); the others are not meaningful yet.
  std::span<const DetectorOutput> outputs;
};

struct ResidualSample {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  // kNone: `available` says whether `residual` holds a value (false while an estimator or a
  // reference warms up). Otherwise the sample is unusable and the generator held its state.
  InputFault fault = InputFault::kNone;
  bool available = false;
  double residual = kNaN;
  double estimate = kNaN;    // see DetectorOutput::estimate
  double nis = kNaN;
  double covariance = kNaN;
};

// The physical meaning of the two CUSUM flags, as short identifiers used in output columns and
// alarm messages: s1 is "residual persistently above +delta", s2 "persistently below -delta".
struct FlagNames {
  std::string s1;
  std::string s2;
};

// The input fault of a value that must be finite.
inline InputFault FiniteFault(double v) {
  return std::isfinite(v) ? InputFault::kNone : InputFault::kNotFinite;
}

}  // namespace hotfire

#endif  // HOTFIRE_RESIDUAL_GENERATOR_H_
