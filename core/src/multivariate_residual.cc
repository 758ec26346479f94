#include "hotfire/multivariate_residual.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace hotfire {
namespace {


}  // namespace

absl::StatusOr<MultivariateResidual> MultivariateResidual::Create(const MultivariateResidualConfig& config,
                                                                  const RunChannels& channels,
                                                                  std::string_view field) {
  const std::string path(field);
  const int64_t p = static_cast<int64_t>(config.channels.size());
  if (p < 2 || p > kMaxChannels) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".channels: must name 2 to ", kMaxChannels, " channels, got ", p));
  }
  MultivariateResidual out;
  out.p_ = static_cast<int>(p);
  for (int i = 0; i < out.p_; ++i) {
    const std::string element = absl::StrCat(path, ".channels[", i, "]");
    absl::StatusOr<int> index = channels.Find(config.channels[i], element, Quantity::kOther);
    if (!index.ok()) return index.status();
    for (int j = 0; j < i; ++j) {
      if (config.channels[j] == config.channels[i]) {
        return absl::InvalidArgumentError(
            absl::StrCat(element, ": channel '", config.channels[i], "' is already channels[", j, "]"));
      }
    }
    out.index_[i] = *index;
  }
  out.method_ = config.method;
  switch (config.method) {
    case MultivariateMethod::kRegression: {
      if (config.target.empty()) {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ".target: a target channel is required for method regression"));
      }
      const auto it = std::find(config.channels.begin(), config.channels.end(), config.target);
      if (it == config.channels.end()) {
        return absl::InvalidArgumentError(absl::StrCat(path, ".target: '", config.target,
                                                       "' is not one of the model's channels (",
                                                       absl::StrJoin(config.channels, ", "), ")"));
      }
      out.target_ = static_cast<int>(it - config.channels.begin());
      out.names_ = {config.target + "_above_model", config.target + "_below_model"};
      break;
    }
    case MultivariateMethod::kPcaSpe:
      if (!config.target.empty()) {
        return absl::InvalidArgumentError(absl::StrCat(
            path, ".target: must be empty for method pca_spe (it predicts no single channel), got '",
            config.target, "'"));
      }
      out.names_ = {"off_model_subspace", "below_calibration_spe"};
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat(path, ".method: unknown method ", static_cast<int>(config.method)));
  }
  if (config.calibration_samples < p + 1 || config.calibration_samples > kMaxCalibrationSamples) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".calibration_samples: must be in [", p + 1, ", ",
                                                   kMaxCalibrationSamples, "] (channels + 1 at least), got ",
                                                   config.calibration_samples));
  }
  if (config.calibration_skip_samples < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".calibration_skip_samples: must be >= 0, got ", config.calibration_skip_samples));
  }
  if (!std::isfinite(config.ridge) || config.ridge < 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".ridge: must be >= 0 and finite, got ", config.ridge));
  }
  if (!(config.variance_fraction > 0 && config.variance_fraction < 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ".variance_fraction: must be in (0, 1), got ", config.variance_fraction));
  }
  if (!(config.update_forgetting_factor > 0 && config.update_forgetting_factor <= 1)) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".update_forgetting_factor: must be in (0, 1], got ",
                                                   config.update_forgetting_factor));
  }
  out.calibration_samples_ = config.calibration_samples;
  out.skip_samples_ = config.calibration_skip_samples;
  out.ridge_ = config.ridge;
  out.variance_fraction_ = config.variance_fraction;
  out.forgetting_ = config.update_forgetting_factor;
  // Every size is set here, once: Step and Fit only write into these.
  out.x_.setZero(out.p_);
  out.mean_.setZero(out.p_);
  out.sigma_.setZero(out.p_, out.p_);
  out.model_mean_.setZero(out.p_);
  out.model_std_.setOnes(out.p_);
  out.weights_.setZero(out.p_);
  out.components_.setZero(out.p_, out.p_ - 1);
  out.eigenvalues_.setZero(out.p_ - 1);
  out.eigen_.compute(Matrix::Identity(out.p_, out.p_));  // sizes its workspace once
  return out;
}

ResidualSample MultivariateResidual::Step(const SampleView& sample, bool learn) {
  ResidualSample out;
  for (int i = 0; i < p_; ++i) {
    const double v = sample.si[index_[i]];
    if (!std::isfinite(v)) {
      out.fault = InputFault::kNotFinite;
      return out;
    }
    x_[i] = v;
  }
  if (!calibrated_) {
    if (skipped_ < skip_samples_) {
      ++skipped_;
      return out;
    }
    // (M1) Welford: d = x - mean_{n-1}, mean_n = mean_{n-1} + d / n, C_n = C_{n-1} + d (x - mean_n)';
    // sigma_ holds the co-moment C (lower triangle) until the window is complete.
    ++count_;
    const double inv_n = 1.0 / static_cast<double>(count_);
    Vector d = x_ - mean_;
    mean_ += d * inv_n;
    for (int j = 0; j < p_; ++j) {
      const double e_j = x_[j] - mean_[j];
      for (int i = j; i < p_; ++i) sigma_(i, j) += d[i] * e_j;
    }
    if (count_ == calibration_samples_) {
      sigma_ *= inv_n;  // population covariance
      calibrated_ = true;
      Fit();
    }
    return out;
  }

  out.available = true;
  switch (method_) {
    case MultivariateMethod::kRegression: {
      // (M3), with the weights of Fit: prediction = mu_t + sum_j w_j (x_j - mu_j).
      double prediction = 0.0;
      for (int j = 0; j < p_; ++j) prediction += weights_[j] * (x_[j] - model_mean_[j]);
      prediction += model_mean_[target_];
      out.estimate = prediction;
      out.residual = x_[target_] - prediction;
      break;
    }
    case MultivariateMethod::kPcaSpe: {
      // (M4): z standardised, y = P'z its scores, e = z - P y off the kept subspace.
      Vector z = (x_ - model_mean_).cwiseQuotient(model_std_);
      Vector y(kept_);
      y.noalias() = components_.leftCols(kept_).transpose() * z;
      z.noalias() -= components_.leftCols(kept_) * y;
      const double spe = z.squaredNorm();
      double t2 = 0.0;
      for (int i = 0; i < kept_; ++i) t2 += y[i] * y[i] / std::max(eigenvalues_[i], kEigenvalueFloor);
      out.estimate = spe;
      out.residual = spe - spe_offset_;
      out.nis = t2;
      break;
    }
  }

  if (forgetting_ < 1.0 && learn) {
    // (M5), d with the mean before the update; lower triangle only, so Sigma stays symmetric.
    const double f = forgetting_;
    const double g = 1.0 - f;
    for (int j = 0; j < p_; ++j) x_[j] -= mean_[j];  // x_ now holds d
    for (int j = 0; j < p_; ++j) {
      for (int i = j; i < p_; ++i) sigma_(i, j) = f * sigma_(i, j) + g * (x_[i] * x_[j]);
    }
    mean_ += g * x_;
    if (++since_refit_ == kRefitEvery) {
      since_refit_ = 0;
      Fit();
    }
  }
  return out;
}

void MultivariateResidual::Fit() {
  // (M2) standardisation.
  model_mean_ = mean_;
  for (int i = 0; i < p_; ++i) {
    const double floor = kStdFloorRelative * (std::abs(mean_[i]) + 1.0);
    model_std_[i] = std::max(std::sqrt(std::max(sigma_(i, i), 0.0)), floor);
  }
  Matrix r(p_, p_);
  for (int j = 0; j < p_; ++j) {
    for (int i = j; i < p_; ++i) {
      r(i, j) = sigma_(i, j) / (model_std_[i] * model_std_[j]);
      r(j, i) = r(i, j);
    }
  }

  switch (method_) {
    case MultivariateMethod::kRegression: {
      // (M3): the others' correlation block and their correlation with the target.
      const int q = p_ - 1;
      Matrix a(q, q);
      Vector b(q);
      for (int jj = 0, j = 0; j < p_; ++j) {
        if (j == target_) continue;
        b[jj] = r(j, target_);
        for (int ii = 0, i = 0; i < p_; ++i) {
          if (i == target_) continue;
          a(ii, jj) = r(i, j);
          ++ii;
        }
        a(jj, jj) += ridge_;
        ++jj;
      }
      Eigen::LDLT<Matrix> ldlt(a);
      Vector beta(q);
      beta = ldlt.solve(b);
      for (int jj = 0, j = 0; j < p_; ++j) {
        if (j == target_) {
          weights_[j] = 0.0;
          continue;
        }
        weights_[j] = model_std_[target_] * beta[jj] / model_std_[j];
        ++jj;
      }
      break;
    }
    case MultivariateMethod::kPcaSpe: {
      // (M4): eigenvalues come ascending; the leading components are the last columns.
      eigen_.compute(r);
      const Eigen::SelfAdjointEigenSolver<Matrix>& eigen = eigen_;
      const Vector& lambda = eigen.eigenvalues();
      const double trace = r.trace();
      int k = 0;
      double kept_sum = 0.0;
      while (k < p_ - 1) {
        kept_sum += lambda[p_ - 1 - k];
        ++k;
        if (kept_sum >= variance_fraction_ * trace) break;
      }
      kept_ = k;
      for (int i = 0; i < k; ++i) {
        components_.col(i) = eigen.eigenvectors().col(p_ - 1 - i);
        eigenvalues_[i] = lambda[p_ - 1 - i];
      }
      double discarded = 0.0;
      for (int i = 0; i < p_ - k; ++i) discarded += lambda[i];
      spe_offset_ = std::max(discarded, 0.0);
      break;
    }
  }
}

}  // namespace hotfire
