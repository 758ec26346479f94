#include "hotfire/circuit_model.h"

#include <cmath>
#include <numbers>

#include "absl/strings/str_format.h"

namespace hotfire {
namespace {

constexpr double kBlasius = 0.3164;

absl::Status CheckPositive(const char* field, double value) {
  if (!std::isfinite(value) || value <= 0.0) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: must be finite and > 0, got %g", field, value));
  }
  return absl::OkStatus();
}

// x^-0.25 by two square roots (bit-reproducible, see the header).
double InverseFourthRoot(double x) { return 1.0 / std::sqrt(std::sqrt(x)); }

// The no-reverse-flow orifice: inflow term sqrt(max(P1 - P2, 0)).
double OrificeRootDrop(double p1, double p2) { return p1 > p2 ? std::sqrt(p1 - p2) : 0.0; }

}  // namespace

absl::Status ValidateCircuitGeometry(const CircuitGeometry& g) {
  const struct {
    const char* field;
    double value;
  } fields[] = {
      {"density_kg_m3", g.density_kg_m3},
      {"viscosity_pa_s", g.viscosity_pa_s},
      {"sound_speed_m_s", g.sound_speed_m_s},
      {"volume_m3", g.volume_m3},
      {"orifice_area_m2", g.orifice_area_m2},
      {"hydraulic_diameter_m", g.hydraulic_diameter_m},
      {"length_m", g.length_m},
  };
  for (const auto& f : fields) {
    if (absl::Status s = CheckPositive(f.field, f.value); !s.ok()) return s;
  }
  return absl::OkStatus();
}

// Eq. (2) of the paper.
double BlasiusPressureDropCoefficient(const CircuitGeometry& g, double q) {
  const double reynolds = q / (std::numbers::pi * g.hydraulic_diameter_m / 4.0 * g.viscosity_pa_s);
  return kBlasius * InverseFourthRoot(reynolds) * g.length_m / g.hydraulic_diameter_m * 0.5;
}

// Eq. (3) of the paper.
double BlasiusM(const CircuitGeometry& g) {
  const double inverse_scale =
      1.0 / (std::numbers::pi * g.hydraulic_diameter_m / 4.0 * g.viscosity_pa_s);
  return kBlasius * InverseFourthRoot(inverse_scale) * g.length_m / g.hydraulic_diameter_m * 0.5;
}

// Eq. (5) of the paper: c = sqrt(rho S^2 / M).
double SteadyStateCoefficient(const CircuitGeometry& g) {
  return g.orifice_area_m2 * std::sqrt(g.density_kg_m3 / BlasiusM(g));
}

double PressureRateCoefficient(const CircuitGeometry& g) {
  return g.sound_speed_m_s * g.sound_speed_m_s / g.volume_m3;
}

// Eq. (4) of the paper.
double CavityPressureRate(const CircuitGeometry& g, double p1, double p2, double q) {
  return PressureRateCoefficient(g) *
         (-q + EighthRoot(q) * SteadyStateCoefficient(g) * OrificeRootDrop(p1, p2));
}

// Eq. (6) of the paper, first line.
double Eq6PressureRate(double p2, double d, double p1, double q, double b) {
  return -b * q + d * EighthRoot(q) * OrificeRootDrop(p1, p2);
}

// Eq. (5) solved for q: q^(7/8) = c sqrt(P1 - P2).
double SteadyStateFlow(double c, double p1, double p2) {
  return std::pow(c * std::sqrt(p1 - p2), 8.0 / 7.0);
}

// Eq. (6) with dP2/dt = 0: sqrt(P1 - P2) = b q / (d q^0.125) = b q^0.875 / d.
double SteadyStateOutletPressure(double d, double p1, double q, double b) {
  const double root_drop = b * q / (d * EighthRoot(q));
  return p1 - root_drop * root_drop;
}

Eq6Step DiscreteEq6Step(double p2, double d, double p1, double q, double b, double h,
                        int substeps) {
  const Eq6StepRow row = DiscreteEq6StepRow(p2, d, p1, q, b, h, substeps);
  Eq6Step out;
  out.p2_next = row.p2_next;
  out.state_jacobian << row.dp2_dp2, row.dp2_dd, 0.0, 1.0;
  out.input_jacobian << row.dp2_dp1, row.dp2_dq, 0.0, 0.0;
  return out;
}

}  // namespace hotfire
