#include "hotfire/ekf.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"
#include "hotfire/circuit_model.h"

namespace hotfire {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kMaxSubsteps = 64;

absl::Status FieldError(const char* field, const char* rule, double value) {
  return absl::InvalidArgumentError(absl::StrFormat("%s: must be %s, got %g", field, rule, value));
}

absl::Status CheckPositive(const char* field, double value) {
  if (std::isfinite(value) && value > 0.0) return absl::OkStatus();
  return FieldError(field, "finite and > 0", value);
}

absl::Status CheckNonNegative(const char* field, double value) {
  if (std::isfinite(value) && value >= 0.0) return absl::OkStatus();
  return FieldError(field, "finite and >= 0", value);
}

}  // namespace

absl::StatusOr<OutletPressureEkf> OutletPressureEkf::Create(const EkfResidualConfig& config) {
  const absl::Status checks[] = {
      CheckPositive("b", config.b),
      CheckNonNegative("initial_d", config.initial_d),
      CheckNonNegative("min_regressor", config.min_regressor),
      CheckPositive("initial_p2_std_pa", config.initial_p2_std_pa),
      CheckPositive("initial_d_relative_std", config.initial_d_relative_std),
      CheckNonNegative("inlet_pressure_noise_pa", config.inlet_pressure_noise_pa),
      CheckNonNegative("mass_flow_noise_kg_s", config.mass_flow_noise_kg_s),
      CheckPositive("outlet_pressure_noise_pa", config.outlet_pressure_noise_pa),
      CheckNonNegative("p2_process_noise_pa", config.p2_process_noise_pa),
      CheckNonNegative("d_relative_random_walk", config.d_relative_random_walk),
  };
  for (const absl::Status& s : checks) {
    if (!s.ok()) return s;
  }
  if (config.substeps < 1 || config.substeps > kMaxSubsteps) {
    return absl::InvalidArgumentError(
        absl::StrFormat("substeps: must be in [1, %d], got %d", kMaxSubsteps, config.substeps));
  }
  return OutletPressureEkf(config);
}

OutletPressureEkf::OutletPressureEkf(const EkfResidualConfig& config)
    : b_(config.b),
      initial_d_(config.initial_d),
      min_regressor_(config.min_regressor),
      initial_p2_variance_(config.initial_p2_std_pa * config.initial_p2_std_pa),
      initial_d_relative_std_(config.initial_d_relative_std),
      p1_noise_variance_(config.inlet_pressure_noise_pa * config.inlet_pressure_noise_pa),
      q_noise_variance_(config.mass_flow_noise_kg_s * config.mass_flow_noise_kg_s),
      measurement_variance_(config.outlet_pressure_noise_pa * config.outlet_pressure_noise_pa),
      p2_process_variance_(config.p2_process_noise_pa * config.p2_process_noise_pa),
      d_relative_random_walk_(config.d_relative_random_walk),
      substeps_(config.substeps) {
}

EkfStep OutletPressureEkf::Held(InputFault fault) const {
  const bool have_state = initialized_;
  return EkfStep{
      .initialized = initialized_,
      .fault = fault,
      .predicted_p2 = kNaN,
      .innovation = kNaN,
      .innovation_variance = kNaN,
      .nis = kNaN,
      .p2_estimate = have_state ? x_(0) : kNaN,
      .d_estimate = have_state ? x_(1) : kNaN,
      .d_variance = have_state ? p_(1, 1) : kNaN,
      .p2_variance = have_state ? p_(0, 0) : kNaN,
  };
}

EkfStep OutletPressureEkf::StepOther(double p1, double q, double z, double h, bool adapt_d) {
  InputFault fault = InputFault::kNone;
  if (!std::isfinite(p1) || !std::isfinite(q) || !std::isfinite(z) || !std::isfinite(h)) {
    fault = InputFault::kNotFinite;
  } else if (h <= 0.0) {
    fault = InputFault::kTimeNotIncreasing;
  } else if (p1 < z) {
    fault = InputFault::kNegativePressureDrop;
  } else if (q <= 0.0) {
    fault = InputFault::kNonPositiveFlow;
  } else if (!initialized_ && initial_d_ == 0.0 && p1 == z) {
    fault = InputFault::kNegativePressureDrop;  // d0 of Eq. (6) at rest needs P1 > P2
  }
  if (fault == InputFault::kNone && !initialized_ && initial_d_ == 0.0 && Regressor(q, p1, z) < min_regressor_) {
    return Held(InputFault::kNone);  // no flow yet to take d0 from: wait, uninitialised
  }
  if (fault != InputFault::kNone) {
    if (initialized_ && fault != InputFault::kTimeNotIncreasing && std::isfinite(h)) {
      held_time_s_ += h;
      ++held_samples_;
    }
    return Held(fault);
  }

  if (!initialized_) {
    // Eq. (6) at rest: d = b q / (q^0.125 sqrt(P1 - P2)).
    const double d0 = initial_d_ > 0.0 ? initial_d_ : b_ * q / Regressor(q, p1, z);
    const double d_std = initial_d_relative_std_ * std::abs(d0);
    x_ << z, d0;
    p_ << initial_p2_variance_, 0.0, 0.0, d_std * d_std;
    const double walk = d_relative_random_walk_ * std::abs(d0);
    d_process_variance_ = walk * walk;
    initialized_ = true;
    EkfStep out = Held(InputFault::kNone);
    out.initialized = false;  // no prediction, hence no residual, on this sample
    return out;
  }

  return PredictUpdate(p1, q, z, h, adapt_d);  // valid, but outside Step's quick test (P1 - P2 overflows)
}

}  // namespace hotfire
