#include "hotfire/rls_residual.h"

#include <cmath>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {

absl::StatusOr<RlsResidual> RlsResidual::Create(const RlsResidualConfig& config, const RunChannels& channels,
                                                std::string_view field) {
  const std::string path(field);
  absl::StatusOr<int> p1 = channels.Find(config.inlet_pressure, path + ".inlet_pressure", Quantity::kPressure);
  if (!p1.ok()) return p1.status();
  int p2 = -1;
  if (!config.outlet_pressure.empty()) {
    absl::StatusOr<int> found = channels.Find(config.outlet_pressure, path + ".outlet_pressure", Quantity::kPressure);
    if (!found.ok()) return found.status();
    p2 = *found;
  } else if (!std::isfinite(config.outlet_pressure_constant_pa) || config.outlet_pressure_constant_pa < 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".outlet_pressure_constant_pa: must be finite and >= 0, got ",
                                                   config.outlet_pressure_constant_pa));
  }
  absl::StatusOr<int> q = channels.FindFlow(config.mass_flow, path + ".mass_flow");
  if (!q.ok()) return q.status();
  absl::StatusOr<CoefficientRls> rls = CoefficientRls::Create(config);
  if (!rls.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ".", rls.status().message()));
  absl::StatusOr<ReferenceMean> reference = ReferenceMean::Create(config.reference);
  if (!reference.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ".reference.", reference.status().message()));
  }
  return RlsResidual(*std::move(rls), *std::move(reference), *p1, p2, config.outlet_pressure_constant_pa, *q);
}

}  // namespace hotfire
