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

}  // namespace hotfire
