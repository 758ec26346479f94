#include "hotfire/ekf.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"
#include "hotfire/circuit_model.h"

namespace hotfire {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kMaxSubsteps = 64;

// A 2x2 matrix as four doubles, with the products the filter needs. Each entry of a product is
// a(i,0) b(0,j) + a(i,1) b(1,j), as Eigen computes a fixed 2x2 product (two terms, so the order
// of the sum does not matter), and no term is dropped: multiplying by an exact 0 still gives
// -0 or NaN where Eigen did. Written out because the Eigen expressions cost temporaries and
// calls on the per-sample path; the results are the same doubles.
struct Mat2 {
  double m00, m01, m10, m11;
};

Mat2 FromEigen(const Eigen::Matrix2d& m) { return Mat2{m(0, 0), m(0, 1), m(1, 0), m(1, 1)}; }

Mat2 Mul(const Mat2& a, const Mat2& b) {
  return Mat2{a.m00 * b.m00 + a.m01 * b.m10, a.m00 * b.m01 + a.m01 * b.m11,
              a.m10 * b.m00 + a.m11 * b.m10, a.m10 * b.m01 + a.m11 * b.m11};
}

Mat2 Mul(const Mat2& a, const Eigen::Matrix2d& b) { return Mul(a, FromEigen(b)); }

// a b^T.
Mat2 MulTransposed(const Mat2& a, const Mat2& b) {
  return Mat2{a.m00 * b.m00 + a.m01 * b.m01, a.m00 * b.m10 + a.m01 * b.m11,
              a.m10 * b.m00 + a.m11 * b.m01, a.m10 * b.m10 + a.m11 * b.m11};
}

Mat2 Add(const Mat2& a, const Mat2& b) { return Mat2{a.m00 + b.m00, a.m01 + b.m01, a.m10 + b.m10, a.m11 + b.m11}; }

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
      measurement_variance_(config.outlet_pressure_noise_pa * config.outlet_pressure_noise_pa),
      p2_process_variance_(config.p2_process_noise_pa * config.p2_process_noise_pa),
      d_relative_random_walk_(config.d_relative_random_walk),
      substeps_(config.substeps) {
  input_noise_.setZero();
  input_noise_(0, 0) = config.inlet_pressure_noise_pa * config.inlet_pressure_noise_pa;
  input_noise_(1, 1) = config.mass_flow_noise_kg_s * config.mass_flow_noise_kg_s;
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

EkfStep OutletPressureEkf::Step(double p1, double q, double p2_measured, double h) {
  const double z = p2_measured;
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

  // Predict over the time since the last valid sample.
  const double span_s = held_time_s_ + h;
  const double samples_spanned = static_cast<double>(held_samples_ + 1);
  held_time_s_ = 0.0;
  held_samples_ = 0;
  const Eq6StepRow step = DiscreteEq6StepRow(x_(0), x_(1), p1, q, b_, span_s, substeps_);
  // The 2x2 algebra is written out (Mat2 above), in the order Eigen evaluated it, so that the
  // results are the same doubles: F = [[dp2_dp2, dp2_dd], [0, 1]], G = [[dp2_dp1, dp2_dq], [0, 0]].
  const Mat2 f{step.dp2_dp2, step.dp2_dd, 0.0, 1.0};
  const Mat2 g{step.dp2_dp1, step.dp2_dq, 0.0, 0.0};
  const Mat2 p = FromEigen(p_);
  Mat2 p_prior = Add(MulTransposed(Mul(f, p), f), MulTransposed(Mul(g, input_noise_), g));
  p_prior.m00 += samples_spanned * p2_process_variance_;
  p_prior.m11 += samples_spanned * d_process_variance_;
  const double x_prior0 = step.p2_next;
  const double x_prior1 = x_(1);

  // Update with H = [1 0]: S is scalar, no inverse.
  const double innovation = z - x_prior0;
  const double s = p_prior.m00 + measurement_variance_;
  const double k0 = p_prior.m00 / s;
  const double k1 = p_prior.m10 / s;
  x_(0) = x_prior0 + k0 * innovation;
  x_(1) = x_prior1 + k1 * innovation;
  // Joseph form (I - K H) P^- (I - K H)^T + R K K^T; I - K H = [[1 - k0, 0], [0 - k1, 1]], and
  // R K K^T as (R K) K^T.
  const Mat2 i_kh{1.0 - k0, 0.0, 0.0 - k1, 1.0};
  const double r = measurement_variance_;
  const double rk0 = r * k0;
  const double rk1 = r * k1;
  const Mat2 joseph = Add(MulTransposed(Mul(i_kh, p_prior), i_kh), Mat2{rk0 * k0, rk0 * k1, rk1 * k0, rk1 * k1});
  // Symmetrised: 0.5 (P + P^T).
  const double off_diagonal = 0.5 * (joseph.m01 + joseph.m10);
  p_(0, 0) = 0.5 * (joseph.m00 + joseph.m00);
  p_(0, 1) = off_diagonal;
  p_(1, 0) = 0.5 * (joseph.m10 + joseph.m01);
  p_(1, 1) = 0.5 * (joseph.m11 + joseph.m11);

  return EkfStep{
      .initialized = true,
      .fault = InputFault::kNone,
      .predicted_p2 = x_prior0,
      .innovation = innovation,
      .innovation_variance = s,
      .nis = innovation * innovation / s,
      .p2_estimate = x_(0),
      .d_estimate = x_(1),
      .d_variance = p_(1, 1),
      .p2_variance = p_(0, 0),
  };
}

}  // namespace hotfire
