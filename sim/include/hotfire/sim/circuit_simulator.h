// The true physics of one section of the water-cooling circuit: the plant behind the simulated
// sensors (scenario.h adds the bench feed, the leak's time course and the sensors).
//
//   supply P1 --[cooling channel, Blasius]--> cavity P2, V --[outlet orifice]--> exhaust (ambient)
//                                                         \--[leak orifice]----> ambient
//
// Equations (SI units throughout: Pa absolute, kg/s, K, s, m):
//   inlet, Eq. (1)-(3) and (5) of the paper:  q_in = c(T_m) * q_in^0.125 * sqrt(P1 - P2), solved in
//       closed form q_in = (c sqrt(P1 - P2))^(8/7); 0 when P1 <= P2 (a check valve in the feed
//       line: no back-flow), with c(T) = sqrt(rho(T) S^2 / M(T)) and
//       M(T) = 0.3164 (pi D_h mu(T) / 4)^0.25 (L / D_h) / 2 (Eq. 3);
//   outlet orifice (NOT in the detectors' model): q_out = Cd A_out sqrt(2 rho(T_out) (P2 - P_ex));
//   leak (the fault): q_leak = (Cd A)_leak sqrt(2 rho(T_out) (P2 - P_ex)), an input;
//   blockage (a fault): a fraction of the cooling channel's flow area S removed (as if some of its
//       parallel channels were plugged, D_h unchanged), an input s = S_open / S in [0, 1]; c is
//       proportional to S in Eq. (5), so the inlet law uses s * c(T_m);
//   cavity, Eq. (1)/(4): dP2/dt = a(T_out)^2 / V * (q_in - q_out - q_leak);
//   water temperature: the outlet temperature T_out = T_in + dT, with
//       d(dT)/dt = (Q / (q_in cp) - dT) / tau_wall, the first-order response of the walls'
//       heat soak to the chamber heat load Q; the inlet section's properties use the mean
//       T_m = T_in + dT / 2, the cavity and orifices use T_out. (q_in is floored at 0.1 kg/s in
//       Q / (q_in cp): a guard against heat with no flow, which the scenario never applies.)
//
// Integration (Step): the cavity is stiff (time constant 1 / (b |df/dP2|) ~ 0.2 ms at the nominal
// point, tending to 0 near P1 = P2 or P2 = P_ex, where the square roots have infinite slope), so
// P2 is advanced by backward Euler, solved by a bracketed Newton iteration. Because
// f(P2) = q_in - q_out - q_leak is non-increasing in P2, g(x) = x - P2_old - dt b f(x) is strictly
// increasing: the step has exactly one root, and backward Euler is unconditionally stable and
// monotone (no overshoot below ambient, no oscillation) for any dt. Steady states are exact fixed
// points (f = 0). The temperature lag uses the exact exponential update with q_in of the previous
// step (it is 5 orders of magnitude slower than the cavity).
//
// Value type; Step touches only *this (no allocation). Not thread-safe to share while stepping.
#ifndef HOTFIRE_SIM_CIRCUIT_SIMULATOR_H_
#define HOTFIRE_SIM_CIRCUIT_SIMULATOR_H_

#include "absl/status/statusor.h"

namespace hotfire::sim {

// Fixed physical parameters of the simulated section. The defaults were chosen before any
// detection result existed (docs/simulator.md says why each is plausible) and are not tuned.
struct CircuitParameters {
  // Cooling channel (inlet section), Eq. (2)-(3). With the defaults c(290 K) = 2.948e-3
  // kg^0.875 s^-0.875 Pa^-0.5, i.e. q = 3.44 kg/s for a 10 bar drop.
  double inlet_hydraulic_diameter_m = 4e-3;  // D_h: 4 mm milled cooling channels
  double inlet_length_m = 0.5;               // L: length of the chamber/nozzle section
  double inlet_flow_area_m2 = 8.6e-5;        // S: about 7 parallel channels of 4 mm
  // Cavity (outlet manifold), Eq. (1).
  double cavity_volume_m3 = 1e-3;            // V_2: one litre of manifold and piping
  // Outlet orifice to the exhaust: sized so P2 = 50.0 bar at P1 = 60 bar and 290 K.
  double outlet_discharge_coefficient = 0.62;  // sharp-edged orifice
  double outlet_area_m2 = 5.61e-5;             // 8.45 mm bore
  double exhaust_pressure_pa = 101325.0;       // outlet and leak discharge to ambient
  // Thermal.
  double supply_temperature_k = 290.0;  // T_in: bench water tank
  double wall_time_constant_s = 15.0;   // heat soak of the chamber walls
};

// What drives the section during one step; values hold over the step (taken at its end).
struct CircuitInputs {
  double p1_pa = 101325.0;    // inlet pressure P1 (bench feed after the regulator), Pa absolute
  double heat_load_w = 0.0;   // heat into the water from the chamber, W
  double leak_cda_m2 = 0.0;   // discharge coefficient times area of the leak, m^2 (< 0 means 0)
  double inlet_area_scale = 1.0;  // open fraction of the cooling channel's flow area (< 0 means 0)
};

class CircuitSimulator {
 public:
  // InvalidArgumentError naming the field when a parameter is not finite or out of range.
  // The section starts at rest: P2 = P1 = initial_pressure_pa, no flow, dT = 0.
  static absl::StatusOr<CircuitSimulator> Create(const CircuitParameters& params,
                                                 double initial_pressure_pa);

  // Advances the state by dt_s > 0 with `inputs` held over the step (see the header comment).
  void Step(const CircuitInputs& inputs, double dt_s);

  // State after the last step.
  double p2_pa() const { return p2_; }
  double inlet_temperature_k() const { return params_.supply_temperature_k; }
  double outlet_temperature_k() const { return params_.supply_temperature_k + delta_t_; }
  double mean_temperature_k() const { return params_.supply_temperature_k + 0.5 * delta_t_; }
  // Flows at that state with the last inputs, kg/s.
  double q_in_kg_s() const { return q_in_; }
  double q_out_kg_s() const { return q_out_; }
  double q_leak_kg_s() const { return q_leak_; }
  // The model coefficients at that state: c of Eq. (5) at T_m (times the open fraction of the
  // channel area, so a blockage shows in it), and b = a(T_out)^2 / V of Eq. (6).
  double c() const { return c_; }
  double b() const { return b_; }
  const CircuitParameters& parameters() const { return params_; }

  // The laws, for the scenario, the docs and tests.
  // c = sqrt(rho S^2 / M) with M of Eq. (3); units kg^0.875 s^-0.875 Pa^-0.5.
  static double BlasiusCoefficient(double density_kg_m3, double viscosity_pa_s,
                                   double hydraulic_diameter_m, double length_m, double area_m2);
  // q = (c sqrt(dp))^(8/7), the solution of Eq. (5) for q; 0 for dp <= 0.
  static double InletFlow(double c, double dp_pa);
  // q = CdA sqrt(2 rho dp); 0 for dp <= 0.
  static double OrificeFlow(double cda_m2, double density_kg_m3, double dp_pa);

 private:
  explicit CircuitSimulator(const CircuitParameters& params, double initial_pressure_pa);
  void UpdateProperties();
  double SolveCavityPressure(double p1, double outflow_k, double dt_b, double* q_in) const;

  CircuitParameters params_;
  double p2_;
  double delta_t_ = 0.0;
  double q_in_ = 0.0, q_out_ = 0.0, q_leak_ = 0.0;
  double c_ = 0.0, b_ = 0.0, rho_out_ = 0.0;
  double last_dt_ = -1.0, thermal_decay_ = 0.0;  // 1 - exp(-dt / tau_wall), cached per dt
};

}  // namespace hotfire::sim

#endif  // HOTFIRE_SIM_CIRCUIT_SIMULATOR_H_
