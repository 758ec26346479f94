// Recursive least squares with exponential forgetting for the scalar model q = c phi of Eq. (5),
// phi = q^0.125 sqrt(P1 - P2): the paper's "parameter identification" of the hydraulic
// characteristic c of one section of the water circuit.
//
// Units: P1, P2 absolute Pa, q kg/s, c in (kg/s)^0.875 / Pa^0.5. The covariance is RLS's P, the
// inverse of the forgotten sum of phi^2, in 1/phi^2: Var(c_hat) ~ P sigma_e^2 for an equation
// error q - c phi of std sigma_e (kg/s).
//
// Per sample (scalar, so no matrix inverse): e = q - c phi, K = P phi / (f + phi^2 P),
// c += K e, P = P / (f + phi^2 P) (= (P - K phi P) / f), then P = min(P, max_covariance).
// With forgetting f the memory is about 1 / (1 - f) samples.
//
// Residual: this class only estimates c. The detector's residual is r(t) = c_hat(t) minus a
// reference of c_hat (RlsResidualConfig::reference), as in the paper ("the difference between
// the identified parameter and its mean value estimated over time"): c is a property of the
// hardware, so a leak or a blockage shows as a drift of c_hat away from its recent mean, while
// the operating point (P1, q) moves freely.
//
// A value type; Step touches only *this and never allocates. Not thread-safe to Step
// concurrently; copies are independent.
#ifndef HOTFIRE_RLS_H_
#define HOTFIRE_RLS_H_

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/status/statusor.h"
#include "hotfire/circuit_model.h"
#include "hotfire/detector_output.h"
#include "hotfire/run_config.h"

namespace hotfire {

struct RlsStep {
  double c_hat;       // estimate after this sample; NaN while not initialized
  double covariance;  // P after this sample
  bool updated;       // this sample changed the estimate by an RLS update
  InputFault fault;   // kNone, or why the sample was rejected (state held)
  bool initialized;   // c_hat is meaningful (initial_c > 0, or a first valid sample was seen)
};

class CoefficientRls {
 public:
  // From RlsResidualConfig's estimator fields: forgetting_factor in (0, 1], initial_c >= 0
  // finite, initial_covariance > 0 finite, min_regressor > 0 finite, max_covariance >=
  // initial_covariance and finite. InvalidArgumentError "<field>: ..." otherwise (the caller
  // prefixes the field's path). The channel names and the reference are not looked at.
  static absl::StatusOr<CoefficientRls> Create(const RlsResidualConfig& config);

  // One sample: P1, P2 absolute Pa, q kg/s.
  // Invalid samples hold the state (updated = false) and report why, checked in this order: any
  // NaN/Inf -> kNotFinite; P1 < P2 -> kNegativePressureDrop; q <= 0 -> kNonPositiveFlow.
  // initial_c == 0: the first valid sample with phi >= min_regressor sets c_hat = q / phi
  // (initialized becomes true; not counted as an update, the covariance stays initial).
  // Anti-wind-up: when phi < min_regressor (q ~ 0, P1 ~ P2, shutdown) the sample carries no
  // information: the update and the forgetting are both skipped, so the covariance does not grow
  // while there is no excitation. The covariance is also clamped to max_covariance.
  RlsStep Step(double p1, double p2, double q) {  // inline: the per-sample path
    if (!std::isfinite(p1) || !std::isfinite(p2) || !std::isfinite(q)) {
      return Report(false, InputFault::kNotFinite);
    }
    if (p1 < p2) return Report(false, InputFault::kNegativePressureDrop);
    if (q <= 0.0) return Report(false, InputFault::kNonPositiveFlow);

    const double phi = Regressor(q, p1, p2);  // Eq. (5)
    if (phi < min_regressor_) return Report(false, InputFault::kNone);  // no excitation: hold
    if (!initialized_) {
      c_hat_ = q / phi;
      initialized_ = true;
      return Report(false, InputFault::kNone);
    }
    // Scalar RLS with forgetting on q = c phi.
    const double denominator = forgetting_ + phi * phi * covariance_;
    const double gain = covariance_ * phi / denominator;
    c_hat_ += gain * (q - c_hat_ * phi);
    covariance_ = std::min(covariance_ / denominator, max_covariance_);
    return Report(true, InputFault::kNone);
  }

  bool initialized() const { return initialized_; }
  double c_hat() const {  // NaN while not initialized
    return initialized_ ? c_hat_ : std::numeric_limits<double>::quiet_NaN();
  }
  double covariance() const { return covariance_; }

 private:
  CoefficientRls(double forgetting, double c0, double p0, double min_regressor,
                 double max_covariance);
  RlsStep Report(bool updated, InputFault fault) const {
    return RlsStep{c_hat(), covariance_, updated, fault, initialized_};
  }

  double forgetting_;
  double min_regressor_;
  double max_covariance_;
  double c_hat_;
  double covariance_;
  bool initialized_;
};

}  // namespace hotfire

#endif  // HOTFIRE_RLS_H_
