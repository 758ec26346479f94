#include "hotfire/sim/circuit_simulator.h"

#include <algorithm>
#include <cmath>
#include <string_view>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "hotfire/sim/fluid_properties.h"

namespace hotfire::sim {
namespace {

// Q / (q cp) uses at least this flow, so a heat load with no flow cannot blow up dT (the scenario
// only heats while water flows; this is a guard, not physics).
constexpr double kMinHeatedFlowKgS = 0.1;

absl::Status CheckRange(std::string_view field, double value, double low, double high) {
  if (!std::isfinite(value) || value < low || value > high) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: must be in [%g, %g], got %g", field, low, high, value));
  }
  return absl::OkStatus();
}

absl::Status CheckPositive(std::string_view field, double value) {
  if (!std::isfinite(value) || value <= 0.0) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: must be > 0, got %g", field, value));
  }
  return absl::OkStatus();
}

absl::Status Validate(const CircuitParameters& p, double initial_pressure_pa) {
  for (absl::Status s : {
           CheckPositive("inlet_hydraulic_diameter_m", p.inlet_hydraulic_diameter_m),
           CheckPositive("inlet_length_m", p.inlet_length_m),
           CheckPositive("inlet_flow_area_m2", p.inlet_flow_area_m2),
           CheckPositive("cavity_volume_m3", p.cavity_volume_m3),
           CheckRange("outlet_discharge_coefficient", p.outlet_discharge_coefficient, 1e-3, 1.0),
           CheckPositive("outlet_area_m2", p.outlet_area_m2),
           CheckPositive("exhaust_pressure_pa", p.exhaust_pressure_pa),
           CheckRange("supply_temperature_k", p.supply_temperature_k, 273.15, 373.15),
           CheckPositive("wall_time_constant_s", p.wall_time_constant_s),
           CheckPositive("initial_pressure_pa", initial_pressure_pa),
       }) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace

double CircuitSimulator::BlasiusCoefficient(double density_kg_m3, double viscosity_pa_s,
                                            double hydraulic_diameter_m, double length_m,
                                            double area_m2) {
  constexpr double kPi = 3.14159265358979323846;
  // Eq. (3): M = 0.3164 * (1 / (pi D_h mu / 4))^-0.25 * (L / D_h) / 2.
  const double m = 0.3164 * std::pow(kPi * hydraulic_diameter_m * viscosity_pa_s / 4.0, 0.25) *
                   (length_m / hydraulic_diameter_m) * 0.5;
  // Eq. (5): c = (rho S^2 / M)^(1/2).
  return std::sqrt(density_kg_m3 * area_m2 * area_m2 / m);
}

double CircuitSimulator::InletFlow(double c, double dp_pa) {
  if (!(dp_pa > 0.0)) return 0.0;
  // q = c q^(1/8) sqrt(dp)  <=>  q^(7/8) = c sqrt(dp).
  return std::pow(c * std::sqrt(dp_pa), 8.0 / 7.0);
}

double CircuitSimulator::OrificeFlow(double cda_m2, double density_kg_m3, double dp_pa) {
  if (!(dp_pa > 0.0)) return 0.0;
  return cda_m2 * std::sqrt(2.0 * density_kg_m3 * dp_pa);
}

absl::StatusOr<CircuitSimulator> CircuitSimulator::Create(const CircuitParameters& params,
                                                          double initial_pressure_pa) {
  if (absl::Status s = Validate(params, initial_pressure_pa); !s.ok()) return s;
  return CircuitSimulator(params, initial_pressure_pa);
}

CircuitSimulator::CircuitSimulator(const CircuitParameters& params, double initial_pressure_pa)
    : params_(params), p2_(initial_pressure_pa) {
  UpdateProperties();
}

void CircuitSimulator::UpdateProperties() {
  const double t_mean = mean_temperature_k();
  const double t_out = outlet_temperature_k();
  c_ = BlasiusCoefficient(WaterDensity(t_mean), WaterViscosity(t_mean),
                          params_.inlet_hydraulic_diameter_m, params_.inlet_length_m,
                          params_.inlet_flow_area_m2);
  const double a = WaterSoundSpeed(t_out);
  b_ = a * a / params_.cavity_volume_m3;
  rho_out_ = WaterDensity(t_out);
}

// Backward Euler on Eq. (1)/(4): the root x of g(x) = x - P2_old - dt b (q_in(x) - k sqrt(x - P_ex)),
// with k = (CdA_out + CdA_leak) sqrt(2 rho). g is strictly increasing, so a bracket [lo, hi] with
// g(lo) <= 0 <= g(hi) holds exactly one root; Newton steps that leave the bracket are replaced by
// bisection. Each iterate costs one evaluation of the laws (one pow, two sqrt), the last one
// included, so the inflow at the root comes for free.
double CircuitSimulator::SolveCavityPressure(double p1, double outflow_k, double dt_b,
                                             double* q_in) const {
  const double p_ex = params_.exhaust_pressure_pa;
  const double x_old = p2_;
  struct Laws {
    double f;     // q_in - q_out - q_leak
    double df;    // its derivative in P2, <= 0
    double q_in;
  };
  auto evaluate = [&](double x) {
    Laws e{0.0, 0.0, 0.0};
    const double dp = p1 - x;
    if (dp > 0.0) {
      e.q_in = InletFlow(c_, dp);
      e.df -= (4.0 / 7.0) * e.q_in / dp;  // d/dx of (c sqrt(p1 - x))^(8/7)
    }
    e.f = e.q_in;
    if (x > p_ex) {
      const double root = std::sqrt(x - p_ex);
      e.f -= outflow_k * root;
      e.df -= 0.5 * outflow_k / root;
    }
    return e;
  };
  double x = x_old;
  Laws e = evaluate(x);
  *q_in = e.q_in;
  if (e.f == 0.0) return x;
  double lo, hi;
  if (e.f > 0.0) {  // g(x_old) < 0; at max(p1, p_ex, x_old) q_in = 0 and g >= 0
    lo = x_old;
    hi = std::max({p1, p_ex, x_old});
  } else {  // g(x_old) > 0; at min(x_old, p_ex) there is no outflow and g <= 0
    lo = std::min(x_old, p_ex);
    hi = x_old;
  }
  // Stop when the next Newton step would be below kTolerancePa: the current iterate (whose laws are
  // already evaluated) is then within ~1e-7 Pa of the root. Testing this before the bracket
  // matters: a step that rounds to nothing would otherwise look like one leaving the bracket.
  constexpr double kTolerancePa = 1e-7;
  for (int iteration = 0; iteration < 200; ++iteration) {
    const double g = x - x_old - dt_b * e.f;
    if (g == 0.0) break;
    if (g < 0.0) lo = x; else hi = x;
    const double step = g / (1.0 - dt_b * e.df);  // the slope is >= 1
    if (std::abs(step) < kTolerancePa) break;
    double next = x - step;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);  // Newton left the bracket: bisect
    x = next;
    e = evaluate(x);
    if (hi - lo < kTolerancePa) break;
  }
  *q_in = e.q_in;
  return x;
}

void CircuitSimulator::Step(const CircuitInputs& inputs, double dt_s) {
  if (dt_s != last_dt_) {
    last_dt_ = dt_s;
    thermal_decay_ = -std::expm1(-dt_s / params_.wall_time_constant_s);
  }
  // Wall heat soak: exact first-order update towards Q / (q cp), with q of the previous step.
  const double target_rise =
      inputs.heat_load_w / (std::max(q_in_, kMinHeatedFlowKgS) * kWaterSpecificHeatJPerKgK);
  delta_t_ += (target_rise - delta_t_) * thermal_decay_;
  UpdateProperties();
  // c is proportional to the flow area S (Eq. 5), so a blockage scales it; 1 leaves it exact.
  c_ *= std::max(inputs.inlet_area_scale, 0.0);

  const double leak_cda = std::max(inputs.leak_cda_m2, 0.0);
  const double outlet_cda = params_.outlet_discharge_coefficient * params_.outlet_area_m2;
  const double sqrt_two_rho = std::sqrt(2.0 * rho_out_);
  p2_ = SolveCavityPressure(inputs.p1_pa, (outlet_cda + leak_cda) * sqrt_two_rho, dt_s * b_, &q_in_);

  const double dp_out = p2_ - params_.exhaust_pressure_pa;
  const double root = dp_out > 0.0 ? std::sqrt(dp_out) : 0.0;
  q_out_ = outlet_cda * sqrt_two_rho * root;
  q_leak_ = leak_cda * sqrt_two_rho * root;
}

}  // namespace hotfire::sim
