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

}  // namespace hotfire
