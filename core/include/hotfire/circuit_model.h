// The water-circuit model of the paper (Eq. 1-6): one cavity fed through one orifice.
//
// P1 is the pressure upstream of the section, P2 the pressure in the cavity at its outlet, q the
// mass flow measured at the outlet. Units are SI throughout: pressures absolute in Pa, mass flow
// in kg/s, time in s, lengths in m; b = a^2 / V is in 1/(m s), c in (kg/s)^0.875 / Pa^0.5 (so
// that q = c q^0.125 sqrt(P1 - P2) holds), d = b c in Pa/s per (kg/s)^0.125 Pa^0.5.
//
// Domain: the model needs q > 0 and P1 >= P2. The orifice is modelled without reverse flow, so
// for P2 > P1 the inflow term is 0 (sqrt(max(P1 - P2, 0))); that is also what the discrete map
// DiscreteEq6Step does. Functions return NaN for q < 0 (and Regressor for P1 < P2): callers that
// face measured data check their inputs first (CoefficientRls, OutletPressureEkf).
//
// q^0.125 is computed as sqrt(sqrt(sqrt(q))), not std::pow: IEEE sqrt is correctly rounded, so
// results are the same bit for bit on every machine (IeeeSqrt, ieee_sqrt.h, on the inline paths).
//
// Free functions on plain values: pure, thread-safe, no allocation.
#ifndef HOTFIRE_CIRCUIT_MODEL_H_
#define HOTFIRE_CIRCUIT_MODEL_H_

#include <cmath>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "hotfire/ieee_sqrt.h"

namespace hotfire {

// The physical description of one section of the cooling circuit.
struct CircuitGeometry {
  double density_kg_m3;         // rho, water density
  double viscosity_pa_s;        // mu, dynamic viscosity
  double sound_speed_m_s;       // a, speed of sound in water
  double volume_m3;             // V2, volume of the outlet cavity
  double orifice_area_m2;       // S, cross-section of the orifice element
  double hydraulic_diameter_m;  // D_h
  double length_m;              // L, characteristic length of the flow
};

// OK when every field is finite and > 0; otherwise InvalidArgumentError naming the field and value
// ("viscosity_pa_s: must be finite and > 0, got 0").
absl::Status ValidateCircuitGeometry(const CircuitGeometry& g);

// q^0.125, bit-reproducible (three square roots). NaN for q < 0.
inline double EighthRoot(double q) { return IeeeSqrt(IeeeSqrt(IeeeSqrt(q))); }

// Eq. (2): Blasius pressure-drop coefficient k_p = 0.3164 Re^-0.25 L / D_h / 2, with the
// Reynolds number Re = q / (pi D_h / 4 mu). Non-dimensional. Needs q > 0.
double BlasiusPressureDropCoefficient(const CircuitGeometry& g, double q);

// Eq. (3): M = 0.3164 (1 / (pi D_h / 4 mu))^-0.25 L / D_h / 2, so that k_p = M q^-0.25.
double BlasiusM(const CircuitGeometry& g);

// Eq. (5): c = sqrt(rho S^2 / M), the steady-state coefficient of q = c q^0.125 sqrt(P1 - P2).
double SteadyStateCoefficient(const CircuitGeometry& g);

// b = a^2 / V2, the coefficient of Eq. (4) and (6), in 1/(m s).
double PressureRateCoefficient(const CircuitGeometry& g);

// Eq. (4): dP2/dt = a^2/V2 (-q + q^0.125 sqrt(rho S^2 / M) sqrt(P1 - P2)), in Pa/s. Equal to
// Eq. (1) with k_p from Eq. (2). No inflow for P2 > P1 (see the domain note above).
double CavityPressureRate(const CircuitGeometry& g, double p1, double p2, double q);

// Eq. (6), first line: dP2/dt = -b q + d q^0.125 sqrt(P1 - P2), in Pa/s; the same clamp for P2 > P1.
double Eq6PressureRate(double p2, double d, double p1, double q, double b);

// Eq. (5): the regressor phi = q^0.125 sqrt(P1 - P2) of q = c phi. NaN for q < 0 or P1 < P2.
inline double Regressor(double q, double p1, double p2) { return EighthRoot(q) * IeeeSqrt(p1 - p2); }

// Eq. (5) solved for q: q^0.875 = c sqrt(P1 - P2), so q = (c sqrt(P1 - P2))^(8/7), in kg/s.
// Needs c >= 0 and P1 >= P2 (NaN otherwise).
double SteadyStateFlow(double c, double p1, double p2);

// Eq. (6) at rest, solved for P2: P2 = P1 - (b q^0.875 / d)^2, in Pa. Needs d > 0, q >= 0.
double SteadyStateOutletPressure(double d, double p1, double q, double b);

// One sample of the discrete model the Kalman filter uses, and its Jacobians.
struct Eq6Step {
  double p2_next;                              // Pa
  Eigen::Matrix2d state_jacobian;              // d(P2_next, d_next) / d(P2, d)
  Eigen::Matrix<double, 2, 2> input_jacobian;  // d(P2_next, d_next) / d(P1, q)
};

// One sample of Eq. (6) by `substeps` backward-Euler sub-steps of tau = h / substeps each, the
// inputs P1, q held over the sample; d is constant (dd/dt = 0), so d_next = d.
//
// Why implicit: the cavity is quasi-static, its time constant 2 sqrt(P1 - P2) / (d q^0.125) is
// 0.2-0.5 ms, so explicit Euler at h = 1 ms has |1 + h df/dP2| > 1 and diverges. Backward Euler
// has a closed form here: with k = d q^0.125 and w = sqrt(P1 - P2_next), the step
// P2_next = P2 + tau (-b q + k w) and P2_next = P1 - w^2 give w^2 + tau k w - A = 0 with
// A = P1 - P2 + tau b q, so w = (-tau k + sqrt(tau^2 k^2 + 4 A)) / 2 and P2_next = P1 - w^2.
// When A <= 0 no inflow is possible (P2_next would be >= P1): w = 0 and P2_next = P2 - tau b q,
// continuous with the first branch at A = 0. For A > 0 and d >= 0 the map is increasing in P2
// with slope 2w / sqrt(tau^2 k^2 + 4A) in [0, 1): it converges to the steady state of Eq. (6)
// monotonically, without overshoot, at any h.
//
// Accuracy and sub-steps: linearised, the cavity is x' = -(x - u) / tau_c around its rest
// pressure u. With the inputs of the sample's end, one step gives x_k = u_k - tau_c u' +
// (tau_c^2 + tau_c h / 2) u'' + ..., the continuous lag tau_c u' exactly to first order (0.3 Pa
// off a fine RK4 integration for the slow inputs of the tests). n > 1 held-input sub-steps settle
// within the sample and lag by only h u' / ((1 + h / (n tau_c))^n - 1): for inputs that vary
// continuously they are less accurate (~130 Pa in the same test); they help only when the inputs
// really are piecewise constant (a step then settles as in the continuous model). Use
// substeps = 1 on sampled bench data.
//
// The Jacobians are analytic (per sub-step, with s = sqrt(tau^2 k^2 + 4A) = 2w + tau k):
//   dP2'/dP2 = 2w/s,  dP2'/dd = 2 tau w^2 q^0.125 / s,  dP2'/dP1 = 1 - 2w/s,
//   dP2'/dq = -(2 tau w / s) (b - 0.125 d q^-0.875 w);   and 1, 0, 0, -tau b when A <= 0,
// chained through the sub-steps. At A = 0 exactly the map is continuous but not differentiable;
// the A <= 0 branch is used there.
// Preconditions (not checked, the filter checks its inputs): q > 0, h > 0, substeps >= 1, all
// finite.
Eq6Step DiscreteEq6Step(double p2, double d, double p1, double q, double b, double h, int substeps);

// DiscreteEq6Step as plain numbers, for the filter's per-sample path: P2_next and the first rows
// of the Jacobians (their second rows are always [0 1] and [0 0], since d_next = d).
// DiscreteEq6Step is built on it, so the two agree bit for bit.
struct Eq6StepRow {
  double p2_next;  // Pa
  double dp2_dp2;  // state_jacobian(0, 0)
  double dp2_dd;   // state_jacobian(0, 1)
  double dp2_dp1;  // input_jacobian(0, 0)
  double dp2_dq;   // input_jacobian(0, 1)
};
Eq6StepRow DiscreteEq6StepRow(double p2, double d, double p1, double q, double b, double h, int substeps);

namespace circuit_model_internal {

// The first row of one backward-Euler sub-step's Jacobians (DiscreteEq6Step's comment).
struct SubStepRow {
  double dx_dp2, dx_dd, dx_dp1, dx_dq;
};

// One backward-Euler sub-step of Eq. (6) from *x (updated in place). tau_bq = tau b q,
// tau_k = tau d q^0.125, tau_k_squared = (tau d)^2 q^0.25 (tau_k^2 up to rounding), dk_dq =
// 0.125 d q^-0.875.
inline SubStepRow BackwardEulerSubStep(double* x, double p1, double b, double tau, double tau_bq, double tau_k,
                                       double tau_k_squared, double q_eighth, double dk_dq) {
  // w^2 + tau k w - A = 0, w = sqrt(P1 - P2_next) >= 0.
  const double a = (p1 - *x) + tau_bq;
  if (a > 0.0) [[likely]] {
    const double s = IeeeSqrt(tau_k_squared + 4.0 * a);
    // w = (s - tau k) / 2 written without the cancellation when A << (tau k)^2; s + tau k > 0.
    // 2/s is divided in parallel with w (not 2w/s after it): a shorter chain to the Jacobian.
    const double w = 2.0 * a / (s + tau_k);
    const double two_over_s = 2.0 / s;
    *x = p1 - w * w;
    // Implicit differentiation of w^2 + tau k w - A = 0: dw/dA = 1/s, dw/dk = -tau w / s.
    const double two_w_over_s = two_over_s * w;
    return SubStepRow{
        two_w_over_s,                          // dA/dP2 = -1
        two_w_over_s * tau * w * q_eighth,     // dk/dd = q^0.125
        1.0 - two_w_over_s,                    // dA/dP1 = +1
        -two_w_over_s * tau * (b - dk_dq * w)  // dA/dq = tau b
    };
  }
  // No inflow: P2_next = P2 - tau b q (>= P1).
  *x = *x - tau_bq;
  return SubStepRow{1.0, 0.0, 0.0, -tau * b};
}

}  // namespace circuit_model_internal

// Defined here, inline, because the filter calls it on every sample.
inline Eq6StepRow DiscreteEq6StepRow(double p2, double d, double p1, double q, double b, double h,
                                     int substeps) {
  const double tau = substeps == 1 ? h : h / substeps;
  const double q_quarter = IeeeSqrt(IeeeSqrt(q));
  const double q_eighth = IeeeSqrt(q_quarter);        // EighthRoot(q), bit for bit
  const double k = d * q_eighth;                      // inflow gain of Eq. (6)
  const double dk_dq = 0.125 * d * (q_eighth / q);    // d(d q^0.125)/dq = 0.125 d q^-0.875
  const double tau_k = tau * k;
  // (tau k)^2 as (tau d)^2 q^0.25: s = sqrt((tau k)^2 + 4A) then waits for two of the eighth
  // root's three square roots, not three (the sample's chain starts at q; docs/performance.md,
  // "Third round"). It differs from tau_k * tau_k by a rounding.
  const double tau_d = tau * d;
  const double tau_k_squared = (tau_d * tau_d) * q_quarter;
  const double tau_bq = tau * b * q;

  // The first sub-step's Jacobian is the map's so far (they start as identity and zero); only
  // their first rows change.
  double x = p2;
  const circuit_model_internal::SubStepRow first =
      circuit_model_internal::BackwardEulerSubStep(&x, p1, b, tau, tau_bq, tau_k, tau_k_squared, q_eighth, dk_dq);
  Eq6StepRow out{0.0, first.dx_dp2, first.dx_dd, first.dx_dp1, first.dx_dq};
  for (int i = 1; i < substeps; ++i) {
    const circuit_model_internal::SubStepRow r =
        circuit_model_internal::BackwardEulerSubStep(&x, p1, b, tau, tau_bq, tau_k, tau_k_squared, q_eighth, dk_dq);
    // Chain rule: the sub-step's Jacobian wrt (P2, d) is [[dx_dp2, dx_dd], [0, 1]].
    out.dp2_dd = r.dx_dp2 * out.dp2_dd + r.dx_dd;
    out.dp2_dp2 = r.dx_dp2 * out.dp2_dp2;
    out.dp2_dp1 = r.dx_dp2 * out.dp2_dp1 + r.dx_dp1;
    out.dp2_dq = r.dx_dp2 * out.dp2_dq + r.dx_dq;
  }
  out.p2_next = x;
  return out;
}

}  // namespace hotfire

#endif  // HOTFIRE_CIRCUIT_MODEL_H_
