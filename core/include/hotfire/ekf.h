// Extended Kalman filter on x = [P2, d] with the dynamics of Eq. (6): the paper's "parallel
// pressure estimation" of the outlet pressure of one section of the water circuit.
//
//   dP2/dt = -b q + d q^0.125 sqrt(P1 - P2),   dd/dt = 0          (Eq. 6)
//
// Inputs are the measured P1 (Pa, absolute) and q (kg/s), the measurement is the measured P2
// (Pa, absolute). The prediction is the discrete map DiscreteEq6Step (backward Euler, exact
// Jacobians; see circuit_model.h for why explicit Euler cannot be used at 1 kHz).
//
// Noise model. The cavity is quasi-static, so the predicted P2 follows the measured inputs almost
// one to one: their noise (P1 100 Pa, q 5 g/s -> about 2 kPa on P2 at the nominal point) dominates
// the 50 Pa P2 sensor. It is carried through the model:
//   Q = G diag(sigma_P1^2, sigma_q^2) G^T + diag(p2_process_noise^2, (d_relative_random_walk |d0|)^2)
// with G the Jacobian of the map wrt (P1, q). Without the first term the filter would be
// overconfident by two orders of magnitude and the innovation would not be ~N(0, S).
//
// Residual. Step reports the innovation z - x_hat^-[0] of the measurement against the prediction
// made before this measurement is used, with its predicted variance S = H P^- H^T + R and the
// NIS = innovation^2 / S. That is the paper's Kalman residual (estimate vs. acquired measure), taken
// before the update because the updated estimate x_hat^+ has already been pulled toward the
// measurement by the gain and would hide part of a fault; under the model the innovations are
// white with known variance S, so innovation / sqrt(S) is ~N(0, 1) and NIS ~ chi^2(1) with mean 1.
// EkfResidualKind::kPredictionMinusMeasurement is -innovation; kNormalizedInnovation is
// -innovation / sqrt(S); kParameterDeviation uses d_estimate (the caller forms these).
//
// A value type: Step touches only *this (Eigen fixed-size matrices, no allocation, no matrix
// inverse, S being scalar). Not thread-safe to Step concurrently; copies are independent.
#ifndef HOTFIRE_EKF_H_
#define HOTFIRE_EKF_H_

#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "hotfire/circuit_model.h"
#include "hotfire/detector_output.h"
#include "hotfire/run_config.h"

namespace hotfire {

struct EkfStep {
  bool initialized;            // false on the sample that initialises the filter and before
  InputFault fault;            // != kNone: state held, nothing else meaningful
  double predicted_p2;         // x_hat^-[0], before the measurement update, Pa
  double innovation;           // z - predicted_p2, Pa
  double innovation_variance;  // S = H P^- H^T + R, Pa^2
  double nis;                  // innovation^2 / S
  double p2_estimate;          // x_hat^+[0], Pa
  double d_estimate;           // x_hat^+[1]
  double d_variance;           // P^+(1,1)
  double p2_variance;          // P^+(0,0), Pa^2
};

class OutletPressureEkf {
 public:
  // From EkfResidualConfig's numeric fields: b > 0; initial_d >= 0; initial_p2_std_pa > 0,
  // initial_d_relative_std > 0; inlet_pressure_noise_pa, mass_flow_noise_kg_s,
  // p2_process_noise_pa, d_relative_random_walk >= 0; outlet_pressure_noise_pa > 0; all finite;
  // substeps in [1, 64]. InvalidArgumentError "<field>: ..." otherwise (the caller prefixes the
  // path). Channel names, the residual kind and the reference are not looked at.
  static absl::StatusOr<OutletPressureEkf> Create(const EkfResidualConfig& config);

  // One sample. h: seconds since the previous sample (> 0; the caller guarantees it).
  // Invalid samples hold the state and report why, in this order: any NaN/Inf (inputs or h) ->
  // kNotFinite; h <= 0 -> kTimeNotIncreasing; P1 < P2 measured -> kNegativePressureDrop;
  // q <= 0 -> kNonPositiveFlow. The time of held samples is not lost: the next valid sample
  // predicts over the whole span since the last valid one, with the per-sample process noise
  // counted once per sample spanned.
  // First valid sample: x = [z, d0], d0 = initial_d or, if 0, the steady state of Eq. (6),
  // d0 = b q / (q^0.125 sqrt(P1 - z)); that needs P1 > z, and P1 == z is then reported as
  // kNegativePressureDrop. With initial_d = 0 and min_regressor > 0, valid samples whose
  // q^0.125 sqrt(P1 - z) is below min_regressor leave the filter uninitialised (a bench at rest:
  // d0 would come from sensor noise, and d's random walk, relative to d0, with it).
  // P(0) = diag(initial_p2_std_pa^2, (initial_d_relative_std d0)^2).
  // Then: predict with DiscreteEq6Step, P^- = F P F^T + Q (see above); update with H = [1 0],
  // R = sigma_P2^2, K = P^- H^T / S, Joseph form P = (I-KH) P^- (I-KH)^T + K R K^T, computed
  // as its upper triangle (P^- is symmetric by construction, so P is too).
  // adapt_d = false (a detector holding a fault): d is neither walked nor updated on this sample
  // (Q's d term 0 and the gain's d row 0; the Joseph form stays exact for that gain), so the
  // filter keeps predicting with the d it had before the fault.
  // Inline: an initialised filter and a valid sample take Predict/Update here; faults and
  // initialisation go out of line (StepOther).
  EkfStep Step(double p1, double q, double p2_measured, double h, bool adapt_d = true) {
    constexpr double kMax = std::numeric_limits<double>::max();
    // Sufficient for a valid sample: P1 - P2 in [0, max] needs both finite and P1 >= P2.
    const double drop = p1 - p2_measured;
    if (initialized_ && drop >= 0.0 && drop <= kMax && q > 0.0 && q <= kMax && h > 0.0 && h <= kMax) [[likely]] {
      return PredictUpdate(p1, q, p2_measured, h, adapt_d);
    }
    return StepOther(p1, q, p2_measured, h, adapt_d);
  }

  bool initialized() const { return initialized_; }
  const Eigen::Vector2d& state() const { return x_; }       // [P2 Pa, d]; meaningful once initialized
  const Eigen::Matrix2d& covariance() const { return p_; }  // P^+

 private:
  explicit OutletPressureEkf(const EkfResidualConfig& config);
  EkfStep Held(InputFault fault) const;
  // Any sample Step does not handle inline: classifies it, holds or initialises, or predicts.
  EkfStep StepOther(double p1, double q, double z, double h, bool adapt_d);
  // Predict over the time since the last valid sample and update with z (a valid sample).
  EkfStep PredictUpdate(double p1, double q, double z, double h, bool adapt_d);

  double b_;
  double initial_d_;
  double min_regressor_;  // with initial_d_ == 0: the excitation d0 waits for
  double initial_p2_variance_;
  double initial_d_relative_std_;
  double p1_noise_variance_;  // sigma_P1^2
  double q_noise_variance_;   // sigma_q^2
  double measurement_variance_;  // R
  double p2_process_variance_;
  double d_relative_random_walk_;
  int substeps_;

  bool initialized_ = false;
  Eigen::Vector2d x_ = Eigen::Vector2d::Zero();
  Eigen::Matrix2d p_ = Eigen::Matrix2d::Zero();
  double d_process_variance_ = 0.0;  // (d_relative_random_walk |d0|)^2, fixed at initialisation
  double held_time_s_ = 0.0;         // time of the held samples since the last valid one
  int64_t held_samples_ = 0;
};

inline EkfStep OutletPressureEkf::PredictUpdate(double p1, double q, double z, double h, bool adapt_d) {
  // Predict over the time since the last valid sample.
  const double span_s = held_time_s_ + h;
  const double samples_spanned = static_cast<double>(held_samples_ + 1);
  held_time_s_ = 0.0;
  held_samples_ = 0;
  const Eq6StepRow step = DiscreteEq6StepRow(x_(0), x_(1), p1, q, b_, span_s, substeps_);
  // F = [[f0, f1], [0, 1]] and G = [[g0, g1], [0, 0]] (their second rows: d_next = d).
  const double f0 = step.dp2_dp2, f1 = step.dp2_dd, g0 = step.dp2_dp1, g1 = step.dp2_dq;
  const double p00 = p_(0, 0), p01 = p_(0, 1), p11 = p_(1, 1);
  // P^- = F P F^T + G diag(sigma_P1^2, sigma_q^2) G^T + Q, its upper triangle.
  const double fp0 = f0 * p00 + f1 * p01;  // (F P)(0, 0)
  const double fp1 = f0 * p01 + f1 * p11;  // (F P)(0, 1) = (F P F^T)(0, 1)
  const double input_term = g0 * p1_noise_variance_ * g0 + g1 * q_noise_variance_ * g1;
  const double prior00 = (fp0 * f0 + fp1 * f1) + input_term + samples_spanned * p2_process_variance_;
  const double prior01 = fp1;
  const double prior11 = adapt_d ? p11 + samples_spanned * d_process_variance_ : p11;
  const double x_prior0 = step.p2_next;

  // Update with H = [1 0]: S is scalar, no inverse; one reciprocal for both gains.
  const double innovation = z - x_prior0;
  const double r = measurement_variance_;
  const double s = prior00 + r;
  const double inverse_s = 1.0 / s;
  const double k0 = prior00 * inverse_s;
  const double k1 = adapt_d ? prior01 * inverse_s : 0.0;
  x_(0) = x_prior0 + k0 * innovation;
  x_(1) = x_(1) + k1 * innovation;
  // Joseph form (I - K H) P^- (I - K H)^T + R K K^T with I - K H = [[a, 0], [-k1, 1]], a = 1 - k0:
  // (I - K H) P^- = [[a prior00, a prior01], [c, e]], c = prior01 - k1 prior00,
  // e = prior11 - k1 prior01; times (I - K H)^T its (0,0), (0,1) = (1,0) and (1,1) entries are
  // a^2 prior00, a c and e - k1 c. Each entry is one expression, so P stays exactly symmetric;
  // P(0,0) is a sum of two non-negative terms.
  const double a = 1.0 - k0;
  const double c = prior01 - k1 * prior00;
  const double e = prior11 - k1 * prior01;
  const double rk0 = r * k0;
  const double post00 = a * (a * prior00) + rk0 * k0;
  const double post01 = a * c + rk0 * k1;
  const double post11 = (e - k1 * c) + r * k1 * k1;
  p_(0, 0) = post00;
  p_(0, 1) = post01;
  p_(1, 0) = post01;
  p_(1, 1) = post11;

  return EkfStep{
      .initialized = true,
      .fault = InputFault::kNone,
      .predicted_p2 = x_prior0,
      .innovation = innovation,
      .innovation_variance = s,
      .nis = innovation * innovation * inverse_s,
      .p2_estimate = x_(0),
      .d_estimate = x_(1),
      .d_variance = post11,
      .p2_variance = post00,
  };
}

}  // namespace hotfire

#endif  // HOTFIRE_EKF_H_
