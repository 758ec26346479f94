#include "hotfire/rls.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"
#include "hotfire/circuit_model.h"

namespace hotfire {
namespace {

absl::Status FieldError(const char* field, const char* rule, double value) {
  return absl::InvalidArgumentError(absl::StrFormat("%s: must be %s, got %g", field, rule, value));
}

}  // namespace

absl::StatusOr<CoefficientRls> CoefficientRls::Create(const RlsResidualConfig& config) {
  const double f = config.forgetting_factor;
  if (!(f > 0.0 && f <= 1.0)) return FieldError("forgetting_factor", "in (0, 1]", f);
  if (!std::isfinite(config.initial_c) || config.initial_c < 0.0) {
    return FieldError("initial_c", "finite and >= 0", config.initial_c);
  }
  if (!std::isfinite(config.initial_covariance) || config.initial_covariance <= 0.0) {
    return FieldError("initial_covariance", "finite and > 0", config.initial_covariance);
  }
  if (!std::isfinite(config.min_regressor) || config.min_regressor <= 0.0) {
    return FieldError("min_regressor", "finite and > 0", config.min_regressor);
  }
  if (!std::isfinite(config.max_covariance) ||
      !(config.max_covariance >= config.initial_covariance)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "max_covariance: must be finite and >= initial_covariance (%g), got %g",
        config.initial_covariance, config.max_covariance));
  }
  return CoefficientRls(f, config.initial_c, config.initial_covariance, config.min_regressor,
                        config.max_covariance);
}

CoefficientRls::CoefficientRls(double forgetting, double c0, double p0, double min_regressor,
                               double max_covariance)
    : forgetting_(forgetting),
      min_regressor_(min_regressor),
      max_covariance_(max_covariance),
      c_hat_(c0),
      covariance_(p0),
      initialized_(c0 > 0.0) {}

double CoefficientRls::c_hat() const {
  return initialized_ ? c_hat_ : std::numeric_limits<double>::quiet_NaN();
}

RlsStep CoefficientRls::Report(bool updated, InputFault fault) const {
  return RlsStep{c_hat(), covariance_, updated, fault, initialized_};
}

RlsStep CoefficientRls::Step(double p1, double p2, double q) {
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

}  // namespace hotfire
