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

#include <Eigen/Core>

#include "absl/status/statusor.h"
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
  // R = sigma_P2^2, K = P^- H^T / S, Joseph form P = (I-KH) P^- (I-KH)^T + K R K^T, symmetrised.
  EkfStep Step(double p1, double q, double p2_measured, double h);

  bool initialized() const { return initialized_; }
  const Eigen::Vector2d& state() const { return x_; }       // [P2 Pa, d]; meaningful once initialized
  const Eigen::Matrix2d& covariance() const { return p_; }  // P^+

 private:
  explicit OutletPressureEkf(const EkfResidualConfig& config);
  EkfStep Held(InputFault fault) const;

  double b_;
  double initial_d_;
  double min_regressor_;  // with initial_d_ == 0: the excitation d0 waits for
  double initial_p2_variance_;
  double initial_d_relative_std_;
  Eigen::Matrix2d input_noise_;  // diag(sigma_P1^2, sigma_q^2)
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

}  // namespace hotfire

#endif  // HOTFIRE_EKF_H_
