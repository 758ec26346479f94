// A learned multivariate residual (issue 12, item 3): a linear model of normal operation over
// p = 2..16 channels, fitted once on a calibration window of valid samples and then frozen or
// slowly updated, whose residual feeds the same adaptive delta and CUSUM as every other generator.
// For benches with many channels and no physical model (SKAB); docs/multivariate.md has the
// derivations, the memory and the cost, and what it is not good for (extrapolating to another
// operating point).
//
// Units: channel values are SI (SampleView::si). kRegression's residual and estimate are in the
// target channel's SI unit; kPcaSpe's are unit-free (standardised variables).
//
// Equations (numbers as in docs/multivariate.md):
//  (M1) calibration: mu = mean of x, Sigma = population covariance (divide by N) over
//       calibration_samples valid samples after skipping calibration_skip_samples, by Welford's
//       co-moment update (no buffer: memory is O(p^2) whatever the window).
//  (M2) sigma_i = max(sqrt(Sigma_ii), kStdFloorRelative * (|mu_i| + 1)): a channel constant during
//       calibration gets this floor instead of a division by zero (it is then standardised by a
//       tiny number, so any later movement of it is a very large, flagged, residual).
//       R = D^-1 Sigma D^-1, D = diag(sigma): the correlation matrix; z = D^-1 (x - mu).
//  (M3) kRegression, target t, others o: (R_oo + ridge I) beta = R_ot (LDLT), and
//       r = x_t - (mu_t + sigma_t sum_j beta_j (x_j - mu_j) / sigma_j); estimate = the prediction.
//  (M4) kPcaSpe: R = V Lambda V' (SelfAdjointEigenSolver), eigenvalues descending; keep the
//       smallest k in [1, p-1] with sum_{i<=k} lambda_i >= variance_fraction * trace(R); P = V[:, :k].
//       SPE = |z - P P' z|^2 (estimate), r = SPE - SPE_0 with SPE_0 = max(sum_{i>k} lambda_i, 0), which is
//       exactly the mean SPE over the calibration window (mean z z' = R there), and is the expected
//       SPE of the current model after an update. nis = Hotelling T^2 = sum_{i<=k} (P'z)_i^2 /
//       max(lambda_i, kEigenvalueFloor).
//  (M5) update_forgetting_factor f < 1, after calibration, on valid samples with learn = true,
//       after the sample's residual is computed: d = x - mu (mu before the update),
//       mu <- mu + (1 - f) d, Sigma <- f Sigma + (1 - f) d d'; the model (M2)-(M4) is refitted
//       after every kRefitEvery such updates, and used unchanged between refits.
//
// Input faults: a non-finite value in any model channel gives fault = kNotFinite; the sample is
// not counted (calibration, skip or update) and the state is held.
//
// Value type, not thread-safe: one owner steps an instance; copies are independent. Step never
// fails and never allocates: every matrix has a fixed maximum size of kMaxChannels (7.7 kB per
// instance, whatever p and calibration_samples).
// Cost per sample: O(p) (kRegression) or O(p k) (kPcaSpe) frozen; + O(p^2) for the update and
// O(p^3) / kRefitEvery amortised for the refit when f < 1.
#ifndef HOTFIRE_MULTIVARIATE_RESIDUAL_H_
#define HOTFIRE_MULTIVARIATE_RESIDUAL_H_

#include <array>
#include <cstdint>
#include <string_view>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "absl/status/statusor.h"
#include "hotfire/residual_generator.h"
#include "hotfire/run_channels.h"
#include "hotfire/run_config.h"

namespace hotfire {

class MultivariateResidual {
 public:
  static constexpr int kMaxChannels = 16;
  // The calibration is streamed (M1), so this bounds only how long warm-up may last (10^4 s at
  // 1 kHz), as ReferenceMean::kMaxReferenceSamples does; memory does not depend on it.
  static constexpr int64_t kMaxCalibrationSamples = 10'000'000;
  static constexpr int64_t kRefitEvery = 100;           // (M5): learned samples between refits
  static constexpr double kStdFloorRelative = 1e-12;    // (M2)
  static constexpr double kEigenvalueFloor = 1e-12;     // (M4): R has a unit diagonal, so O(1) scale

  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxChannels, kMaxChannels>;
  using Vector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxChannels, 1>;

  // `field` is the config path of this residual ("detectors[2].multivariate"); every error is an
  // InvalidArgumentError "<field>.<member>: ...". Checked: channels.size() in [2, kMaxChannels],
  // each a known channel, no name twice; kRegression: target non-empty and one of channels;
  // kPcaSpe: target empty (a target there is refused, not ignored: the method has none);
  // calibration_samples in [channels.size() + 1, kMaxCalibrationSamples];
  // calibration_skip_samples >= 0; ridge >= 0 and finite; variance_fraction in (0, 1);
  // update_forgetting_factor in (0, 1]. Every field is checked whatever the method.
  static absl::StatusOr<MultivariateResidual> Create(const MultivariateResidualConfig& config,
                                                     const RunChannels& channels, std::string_view field);

  // One sample. `learn`: false while the detector holds (a flag is up): the slow update (M5) is
  // skipped. The calibration takes every valid sample whatever `learn` (no flag can be up then).
  // available = false while skipping and calibrating, including the sample that completes it.
  ResidualSample Step(const SampleView& sample, bool learn);

  // kRegression: "<target>_above_model" / "<target>_below_model" (measured above the prediction);
  // kPcaSpe: "off_model_subspace" / "below_calibration_spe".
  FlagNames flag_names() const { return names_; }

  bool calibrated() const { return calibrated_; }
  // kPcaSpe: the principal components kept, k of (M4); 0 before calibration and for kRegression.
  int components() const { return calibrated_ && method_ == MultivariateMethod::kPcaSpe ? kept_ : 0; }

 private:
  MultivariateResidual() = default;
  void Fit();  // (M2)-(M4) from mean_ and the lower triangle of sigma_

  // Configuration.
  MultivariateMethod method_ = MultivariateMethod::kRegression;
  int p_ = 0;
  int target_ = -1;  // kRegression: position of the target in the model's channels
  std::array<int, kMaxChannels> index_{};  // sample.si index of each model channel
  int64_t calibration_samples_ = 0;
  int64_t skip_samples_ = 0;
  double ridge_ = 0.0;
  double variance_fraction_ = 0.0;
  double forgetting_ = 1.0;
  FlagNames names_;

  // Running statistics: during calibration mean_ and the co-moment (M1); after it, mu and Sigma
  // of (M5). Only the lower triangle of sigma_ is kept up to date.
  int64_t skipped_ = 0;
  int64_t count_ = 0;
  bool calibrated_ = false;
  int64_t since_refit_ = 0;
  Vector mean_;
  Matrix sigma_;
  Vector x_;  // scratch: this sample's model channels, then (M5)'s d

  // The fitted model (a snapshot of mean_ and sigma_ at the last fit).
  Vector model_mean_;
  Vector model_std_;
  Vector weights_;      // kRegression: sigma_t beta_j / sigma_j per channel, 0 at the target
  Matrix components_;   // kPcaSpe: P, p x k, the leading eigenvectors of R
  Vector eigenvalues_;  // kPcaSpe: the k kept eigenvalues, descending
  int kept_ = 0;
  double spe_offset_ = 0.0;  // SPE_0 of (M4)
  // kPcaSpe's workspace, sized in Create (a local one trips GCC 12's -Wmaybe-uninitialized).
  Eigen::SelfAdjointEigenSolver<Matrix> eigen_;
};

}  // namespace hotfire

#endif  // HOTFIRE_MULTIVARIATE_RESIDUAL_H_
