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

double EighthRoot(double q) { return std::sqrt(std::sqrt(std::sqrt(q))); }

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

// Eq. (5) of the paper.
double Regressor(double q, double p1, double p2) { return EighthRoot(q) * std::sqrt(p1 - p2); }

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
  const double tau = h / substeps;
  const double q_eighth = EighthRoot(q);
  const double k = d * q_eighth;             // inflow gain of Eq. (6)
  const double dk_dq = 0.125 * d * q_eighth / q;  // d(d q^0.125)/dq = 0.125 d q^-0.875
  const double tau_k = tau * k;

  Eq6Step out;
  out.state_jacobian.setIdentity();
  out.input_jacobian.setZero();
  double x = p2;
  for (int i = 0; i < substeps; ++i) {
    // Backward Euler on Eq. (6): w^2 + tau k w - A = 0, w = sqrt(P1 - P2_next) >= 0.
    const double a = p1 - x + tau * b * q;
    double dx_dp2, dx_dd, dx_dp1, dx_dq;
    if (a > 0.0) {
      const double s = std::sqrt(tau_k * tau_k + 4.0 * a);
      // w = (s - tau k) / 2 written without the cancellation when A << (tau k)^2; s + tau k > 0.
      const double w = 2.0 * a / (s + tau_k);
      x = p1 - w * w;
      // Implicit differentiation of w^2 + tau k w - A = 0: dw/dA = 1/s, dw/dk = -tau w / s.
      const double two_w_over_s = 2.0 * w / s;
      dx_dp2 = two_w_over_s;                            // dA/dP2 = -1
      dx_dd = two_w_over_s * tau * w * q_eighth;        // dk/dd = q^0.125
      dx_dp1 = 1.0 - two_w_over_s;                      // dA/dP1 = +1
      dx_dq = -two_w_over_s * tau * (b - dk_dq * w);    // dA/dq = tau b
    } else {
      // No inflow: P2_next = P2 - tau b q (>= P1).
      x = x - tau * b * q;
      dx_dp2 = 1.0;
      dx_dd = 0.0;
      dx_dp1 = 0.0;
      dx_dq = -tau * b;
    }
    // Chain rule: the sub-step's Jacobian wrt (P2, d) is [[dx_dp2, dx_dd], [0, 1]].
    const double j_p2 = out.state_jacobian(0, 0);
    const double j_d = out.state_jacobian(0, 1);
    out.state_jacobian(0, 0) = dx_dp2 * j_p2;
    out.state_jacobian(0, 1) = dx_dp2 * j_d + dx_dd;
    out.input_jacobian(0, 0) = dx_dp2 * out.input_jacobian(0, 0) + dx_dp1;
    out.input_jacobian(0, 1) = dx_dp2 * out.input_jacobian(0, 1) + dx_dq;
  }
  out.p2_next = x;
  return out;
}

}  // namespace hotfire
