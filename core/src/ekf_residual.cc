#include "hotfire/ekf_residual.h"

#include <cmath>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {

absl::StatusOr<EkfResidual> EkfResidual::Create(const EkfResidualConfig& config, const RunChannels& channels,
                                                std::string_view field) {
  const std::string path(field);
  absl::StatusOr<int> p1 = channels.Find(config.inlet_pressure, path + ".inlet_pressure", Quantity::kPressure);
  if (!p1.ok()) return p1.status();
  absl::StatusOr<int> p2 = channels.Find(config.outlet_pressure, path + ".outlet_pressure", Quantity::kPressure);
  if (!p2.ok()) return p2.status();
  absl::StatusOr<int> q = channels.FindFlow(config.mass_flow, path + ".mass_flow");
  if (!q.ok()) return q.status();
  absl::StatusOr<OutletPressureEkf> ekf = OutletPressureEkf::Create(config);
  if (!ekf.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ".", ekf.status().message()));
  absl::StatusOr<ReferenceMean> reference = ReferenceMean::Create(config.reference);
  if (!reference.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".reference.", reference.status().message()));
  }
  FlagNames names;
  if (config.residual == EkfResidualKind::kParameterDeviation) {
    names = {"d_above_reference", "d_below_reference"};
  } else {
    names = {config.outlet_pressure + "_below_model", config.outlet_pressure + "_above_model"};
  }
  return EkfResidual(*std::move(ekf), *std::move(reference), config.residual, *p1, *p2, *q, std::move(names));
}

ResidualSample EkfResidual::Step(const SampleView& sample) {
  ResidualSample out;
  const EkfStep step = ekf_.Step(sample.si[p1_], sample.si[q_], sample.si[p2_], sample.dt_s);
  out.fault = step.fault;
  if (out.fault != InputFault::kNone || !step.initialized) return out;
  out.estimate = step.predicted_p2;
  out.nis = step.nis;
  out.covariance = step.d_variance;
  const double prediction_minus_measurement = -step.innovation;
  switch (kind_) {
    case EkfResidualKind::kPredictionMinusMeasurement:
      out.residual = prediction_minus_measurement;
      break;
    case EkfResidualKind::kNormalizedInnovation:
      out.residual = prediction_minus_measurement / std::sqrt(step.innovation_variance);
      break;
    case EkfResidualKind::kParameterDeviation: {
      const double reference = reference_.Step(step.d_estimate);
      out.estimate = step.d_estimate;
      out.residual = step.d_estimate - reference;  // NaN while the reference warms up
      break;
    }
  }
  out.available = !std::isnan(out.residual);
  return out;
}

}  // namespace hotfire
