// A simulated test run of the water-cooling section: the analogue of the paper's reference firing
// (whose data are not public), made richer than the detectors' model so that detection is not
// tested on the model it assumes. docs/simulator.md has the equations, every parameter with its
// source and the events timeline.
//
// Simulate() drives the plant of circuit_simulator.h with
//   - the bench feed P1: a set-point profile (start-up ramp, optional set-point changes, stop),
//     through a first-order regulator lag, plus low-frequency supply ripple;
//   - the chamber heat load (on from ignition, at the end of the start-up ramp, until the stop);
//   - the faults (FaultKind; each labelled LabelKind::kFault with FaultKindName as its name):
//     * leak: CdA_leak(t) = leak_fraction * CdA_out * envelope(t) * m(t), so that with m = 1 the
//       leak flow is exactly leak_fraction times the outlet flow at any P2; m(t) >= 0 fluctuates
//       (sinusoids of 1.3-7.6 Hz plus filtered noise) and the P2 sensor gets extra noise;
//     * blockage: a fraction f * envelope(t) of the cooling channel's flow area removed, so c of
//       Eq. (5) becomes (1 - f envelope(t)) c (circuit_simulator.h);
//     * sensor_drift: the p_out reading (only the sensor, not the plant) gains
//       rate * (t - onset) from the onset, and snaps back to 0 at the end;
//   - sensor-noise bursts (not faults, LabelKind::kNuisance "noise_burst"): one channel's noise std
//     multiplied by a factor over a short interval;
// and measures it through sensors with a first-order lag, Gaussian noise whose standard deviation
// grows linearly from the start to the end of the run, and optional quantisation.
//
// Units: SI throughout (Pa absolute, kg/s, K, s); option names carry their unit. Recording
// channels: p_in (P1, Pa), p_out (P2, Pa), q (outlet mass flow, kg/s), t_in and t_out (water
// temperatures, K). Sample i is at time_ns = round(i * 1e9 / sample_rate_hz).
//
// Determinism: the same options and seed give the same bytes, run after run. The random numbers
// are the same on every platform (random.h); the physics also calls std::pow, exp, sin and cos,
// so bit-identity across machines holds for the same libm (glibc on x86-64 here; glibc may pick
// FMA builds of these on CPUs that have FMA, whose last bits can differ in rare cases). Each
// random purpose has its own stream, so runs that differ only in the leak (or only in
// noise_scale, or only in a blockage, drift or noise burst) share the supply ripple and the sensor
// noise realisation sample for sample: the new faults and bursts draw no random numbers.
//
// Functions are thread-safe (no shared state); Simulate allocates before its time loop only.
#ifndef HOTFIRE_SIM_SCENARIO_H_
#define HOTFIRE_SIM_SCENARIO_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/labels.h"
#include "hotfire/recording.h"
#include "hotfire/sim/circuit_simulator.h"

namespace hotfire::sim {

inline constexpr std::string_view kChannelInletPressure = "p_in";    // Pa absolute
inline constexpr std::string_view kChannelOutletPressure = "p_out";  // Pa absolute
inline constexpr std::string_view kChannelMassFlow = "q";            // kg/s, outlet flow
inline constexpr std::string_view kChannelInletTemperature = "t_in";    // K
inline constexpr std::string_view kChannelOutletTemperature = "t_out";  // K

// A commanded change of the supply set-point, ramped over ScenarioOptions::setpoint_change_ramp_s.
struct SetpointChange {
  double time_s = 0.0;       // start of the ramp
  double setpoint_pa = 0.0;  // new P1 set-point, Pa absolute
};

// The kinds of fault the simulator makes: the one place that maps a kind to its name.
enum class FaultKind : uint8_t {
  kLeak = 0,         // "leak": an unmeasured outflow from the cavity (ScenarioOptions::leak_*)
  kBlockage = 1,     // "blockage": part of the cooling channel's flow area removed (Blockage)
  kSensorDrift = 2,  // "sensor_drift": the p_out reading drifts linearly (OutletSensorDrift)
};
std::string_view FaultKindName(FaultKind kind);  // also the fault label's name
std::optional<FaultKind> ParseFaultKind(std::string_view name);

// A partial blockage of the cooling channel (inlet section): the fraction area_fraction * e(t) of
// its flow area S is removed, e(t) the same envelope as the leak's (cosine ramp in over
// onset_ramp_s from onset_s, held, cosine ramp out over close_ramp_s ending at end_s). Since
// c = sqrt(rho S^2 / M) (Eq. 5), c becomes (1 - area_fraction e(t)) c: at a fixed P1 the flow and
// P2 fall to the new balance of the inlet law and the outlet orifice.
struct Blockage {
  double onset_s = 37.0;
  double end_s = 48.5;
  double onset_ramp_s = 1.0;
  double close_ramp_s = 0.2;
  double area_fraction = 0.02;  // f in (0, 0.9]
};

// A drifting outlet-pressure sensor: for onset_s < t < end_s the p_out reading gains
// rate_pa_per_s * (t - onset_s), added after the sensor's lag (an offset drift of its
// electronics); at end_s it snaps back to 0. The plant is untouched.
struct OutletSensorDrift {
  double onset_s = 37.0;
  double end_s = 48.5;
  double rate_pa_per_s = 500.0;  // signed; |rate| <= 1e6
};

// A sensor-noise burst, not a fault: over [start_s, start_s + duration_s) the channel's noise std
// sigma(t) is multiplied by `factor` (the plant and the other channels are untouched; the burst's
// noise comes from the channel's own stream, so only its size changes).
struct NoiseBurst {
  std::string channel = "p_out";  // one of the recording's channels
  double start_s = 20.0;
  double duration_s = 1.0;
  double factor = 5.0;  // in [0, 1000]
};

// One change of the commanded arming state (the bench sequence): a run configuration's
// `arming` entry {"t_s": t_s, "armed": armed}.
struct ArmingStep {
  double t_s = 0.0;
  bool armed = false;
};

// One measured channel: y' = (x - y) / tau, then y + noise, then quantisation.
struct SensorModel {
  double time_constant_s = 0.0;  // first-order lag; 0: none
  double noise_std_start = 0.0;  // noise std at t = 0, channel unit
  double noise_std_end = 0.0;    // noise std at t = duration_s (linear in between)
  double quantization = 0.0;     // step in channel unit; 0: none
};

// Fixed shapes of the disturbances (chosen with the other parameters, before any detection result).
// Supply ripple at the nominal 60 bar; it scales with the regulated gauge pressure.
inline constexpr double kRippleFrequenciesHz[] = {0.37, 1.13};
inline constexpr double kRippleAmplitudesPa[] = {1500.0, 700.0};
inline constexpr double kRippleNoiseStdPa = 400.0;        // Ornstein-Uhlenbeck component ...
inline constexpr double kRippleNoiseTimeConstantS = 0.5;  // ... with this correlation time
inline constexpr double kRippleReferenceGaugePa = 60e5 - 101325.0;
// Leak-area modulation m(t) = max(0, 1 + s * (sum a_k sin(2 pi f_k t + phi_k) + n(t))), s =
// leak_fluctuation_scale, n an Ornstein-Uhlenbeck process.
inline constexpr double kLeakFrequenciesHz[] = {1.3, 2.9, 4.7, 7.6};
inline constexpr double kLeakAmplitudes[] = {0.25, 0.20, 0.15, 0.10};  // relative to the mean area
inline constexpr double kLeakNoiseStd = 0.15;
inline constexpr double kLeakNoiseTimeConstantS = 0.05;
// Chamber heat load: ramps in over this time from ignition and out over it from the stop command.
inline constexpr double kHeatRampS = 0.5;

// Every option, with defaults that make the reference run.
struct ScenarioOptions {
  // Run.
  double duration_s = 60.0;
  double sample_rate_hz = 1000.0;
  uint64_t seed = 1;
  double internal_step_s = 20e-6;  // upper bound: the step used divides the sample period exactly

  // Bench feed, P1. Ambient is circuit.exhaust_pressure_pa.
  double setpoint_pa = 60e5;              // steady firing set-point, Pa absolute
  double outlet_area_scale = 1.0;         // scales circuit.outlet_area_m2: the flow / P2 operating point
  double startup_time_s = 1.0;            // start of the ramp from ambient
  double startup_ramp_s = 2.5;
  std::vector<SetpointChange> setpoint_changes;  // in time order, between start-up and stop
  double setpoint_change_ramp_s = 1.0;
  double stop_time_s = 56.0;              // stop command: P1 ramps down to ambient
  double stop_ramp_s = 1.0;
  double settle_s = 2.0;                  // a commanded transient's label lasts its ramp + this
  double regulator_time_constant_s = 0.05;
  double supply_ripple_scale = 1.0;       // 0: no ripple

  // Chamber heat load into the water during firing: 15 K outlet rise at 3.44 kg/s.
  double heat_load_w = 2.15e5;

  // The leak (the fault to detect). leak_fraction = 0: a fault-free run, no leak label.
  double leak_fraction = 0.005;     // leak flow / outlet flow (at equal P2), in [0, 0.2]
  double leak_onset_s = 37.0;       // event 1: the leak starts opening
  double leak_end_s = 48.5;         // event 2: the leak has closed again
  double leak_onset_ramp_s = 1.0;   // opening time (a growing crack)
  double leak_close_ramp_s = 0.2;   // closing time (back to nominal)
  double leak_fluctuation_scale = 1.0;  // 0: a constant area
  double leak_extra_p2_noise_pa = 80.0; // extra P2 sensor noise std during the leak

  // The other faults and the noise bursts; none by default (one fault per run is the common case,
  // several of any kinds may be given; overlapping blockages multiply their open fractions,
  // overlapping drifts add).
  std::vector<Blockage> blockages;
  std::vector<OutletSensorDrift> p_out_drifts;
  std::vector<NoiseBurst> noise_bursts;

  // Sensors. noise_scale multiplies every noise std (0: noise-free), including the leak's.
  double noise_scale = 1.0;
  SensorModel p_in{0.002, 200.0, 600.0, 0.0};
  SensorModel p_out{0.002, 50.0, 150.0, 0.0};
  SensorModel q{0.020, 0.002, 0.006, 0.0};
  SensorModel t_in{0.5, 0.05, 0.15, 0.0};
  SensorModel t_out{0.5, 0.05, 0.15, 0.0};

  CircuitParameters circuit;
};

struct SimulatedRun {
  Recording recording;  // channels p_in, p_out, q, t_in, t_out
  // Start-up, set-point change(s), stop (kCommandedTransient); leak, blockage, sensor_drift
  // (kFault); noise_burst (kNuisance); in order of their start.
  Labels labels;
  // Ground truth per sample, aligned with recording.time_ns.
  std::vector<double> true_leak_kg_s;  // leak mass flow
  std::vector<double> true_c;          // c(T) of Eq. (5) at T_m, times the channel's open fraction
  std::vector<double> true_p2;         // cavity pressure before the sensor, Pa
  std::vector<double> true_b;          // b = a(T_out)^2 / V of Eq. (6), 1/(m s)
  std::vector<double> true_inlet_area_scale;  // open fraction of the channel area (1: no blockage)
  std::vector<double> true_p_out_drift_pa;    // the p_out sensor's drift offset, Pa
  // The bench's commanded arming (CommandedArming of the options).
  std::vector<ArmingStep> arming;
};

// The arming schedule the bench sequence commands: disarmed from 0 s, armed at the end of the
// start-up label, disarmed over each set-point change's label (overlapping ones merged) and from
// the stop on. Times in s, in increasing order, within [0, duration_s].
std::vector<ArmingStep> CommandedArming(const ScenarioOptions& options);

// OkStatus, or InvalidArgumentError whose message starts with the field's name, e.g.
// "leak_fraction: must be in [0, 0.2], got 0.5", "setpoint_changes[1].time_s: ..." or
// "blockages[0].area_fraction: ...".
absl::Status ValidateScenario(const ScenarioOptions& options);

// Called with the fraction done, about once per simulated second and at the end.
using ProgressCallback = std::function<void(double fraction_done)>;

// Validates, then simulates. Deterministic in `options`.
absl::StatusOr<SimulatedRun> Simulate(const ScenarioOptions& options,
                                      const ProgressCallback& progress = nullptr);

}  // namespace hotfire::sim

#endif  // HOTFIRE_SIM_SCENARIO_H_
