// The water-cooling section restated for the simulator's tests, independently of the simulator:
// the paper's Eq. (2)-(5) and the orifice equation at one temperature, solved by bisection; and the
// small helpers the scenario and fault tests share (a quiet scenario, sample lookup by time).
#ifndef HOTFIRE_TESTS_SIM_PLANT_REFERENCE_H_
#define HOTFIRE_TESTS_SIM_PLANT_REFERENCE_H_

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "absl/status/statusor.h"
#include "gtest/gtest.h"
#include "hotfire/sim/fluid_properties.h"
#include "hotfire/sim/scenario.h"

namespace hotfire::sim::test_plant {

inline constexpr double kAmbient = 101325.0;
enum Channel { kPin = 0, kPout = 1, kQ = 2, kTin = 3, kTout = 4 };

// `open`: the cooling channel's open area fraction (c is proportional to the flow area S, so a
// blockage of fraction f is open = 1 - f).
struct ReferenceSection {
  double open = 1.0;
  double t_k = 290.0;
  double outlet_cda = 0.62 * 5.61e-5;
  double Rho() const { return WaterDensity(t_k); }
  double C() const {
    const double pi = std::acos(-1.0);
    const double m = 0.3164 * std::pow(pi * 4e-3 * WaterViscosity(t_k) / 4.0, 0.25) * (0.5 / 4e-3) / 2.0;
    return open * std::sqrt(Rho() * 8.6e-5 * 8.6e-5 / m);
  }
  double Inflow(double p1, double p2) const {
    return p1 > p2 ? std::pow(C() * std::sqrt(p1 - p2), 8.0 / 7.0) : 0.0;
  }
  double Outflow(double p2) const {
    return p2 > kAmbient ? outlet_cda * std::sqrt(2.0 * Rho() * (p2 - kAmbient)) : 0.0;
  }
  // P2 where the inflow equals (1 + leak_fraction) times the outlet flow, by bisection.
  double EquilibriumP2(double p1, double leak_fraction = 0.0) const {
    double lo = kAmbient, hi = p1;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      if (Inflow(p1, mid) > (1.0 + leak_fraction) * Outflow(mid)) lo = mid; else hi = mid;
    }
    return 0.5 * (lo + hi);
  }
};

// Noise-free, ripple-free, unheated (290 K throughout), leak-free: the plant alone, for
// closed-form comparisons; every difference a test then makes is its own.
inline ScenarioOptions Quiet(double duration_s) {
  ScenarioOptions o;
  o.duration_s = duration_s;
  o.noise_scale = 0.0;
  o.supply_ripple_scale = 0.0;
  o.heat_load_w = 0.0;
  o.leak_fraction = 0.0;
  return o;
}

inline int64_t IndexAt(const SimulatedRun& run, double t_s) {
  const auto it = std::lower_bound(run.recording.time_ns.begin(), run.recording.time_ns.end(),
                                   std::llround(t_s * 1e9));
  return it - run.recording.time_ns.begin();
}

inline double TimeOf(const SimulatedRun& run, int64_t i) { return static_cast<double>(run.recording.time_ns[i]) * 1e-9; }

inline SimulatedRun MustSimulate(const ScenarioOptions& o) {
  absl::StatusOr<SimulatedRun> run = Simulate(o);
  EXPECT_TRUE(run.ok()) << run.status();
  return run.ok() ? *std::move(run) : SimulatedRun{};
}

}  // namespace hotfire::sim::test_plant

#endif  // HOTFIRE_TESTS_SIM_PLANT_REFERENCE_H_
