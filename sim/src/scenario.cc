#include "hotfire/sim/scenario.h"

#include <algorithm>
#include <vector>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"
#include "hotfire/sim/random.h"

namespace hotfire::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int64_t kMaxSamples = 50'000'000;
constexpr double kMinSetpointPa = 5e5;
constexpr double kMaxSetpointPa = 2e7;
constexpr double kDisturbanceTickS = 1e-3;

// Random streams, one per purpose (see the header on determinism).
enum Stream : uint64_t {
  kStreamRipple = 0,
  kStreamLeak = 1,
  kStreamNoiseInletPressure = 2,
  kStreamNoiseOutletPressure = 3,
  kStreamNoiseMassFlow = 4,
  kStreamNoiseInletTemperature = 5,
  kStreamNoiseOutletTemperature = 6,
  kStreamNoiseLeakExtra = 7,
};

absl::Status RangeError(absl::string_view field, double low, double high, double value) {
  return absl::InvalidArgumentError(
      absl::StrFormat("%s: must be in [%g, %g], got %g", field, low, high, value));
}

absl::Status CheckRange(absl::string_view field, double value, double low, double high) {
  if (!std::isfinite(value) || value < low || value > high) return RangeError(field, low, high, value);
  return absl::OkStatus();
}

absl::Status CheckPositive(absl::string_view field, double value, double high) {
  if (!std::isfinite(value) || value <= 0.0 || value > high) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: must be in (0, %g], got %g", field, high, value));
  }
  return absl::OkStatus();
}

absl::Status CheckAtLeast(absl::string_view field, double value, double low, absl::string_view why) {
  if (!std::isfinite(value) || value < low) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: must be >= %g (%s), got %g", field, low, why, value));
  }
  return absl::OkStatus();
}

absl::Status CheckSensor(absl::string_view name, const SensorModel& s) {
  for (absl::Status st : {
           CheckRange(absl::StrCat(name, ".time_constant_s"), s.time_constant_s, 0.0, 10.0),
           CheckRange(absl::StrCat(name, ".noise_std_start"), s.noise_std_start, 0.0, 1e9),
           CheckRange(absl::StrCat(name, ".noise_std_end"), s.noise_std_end, 0.0, 1e9),
           CheckRange(absl::StrCat(name, ".quantization"), s.quantization, 0.0, 1e9),
       }) {
    if (!st.ok()) return st;
  }
  return absl::OkStatus();
}

int64_t SampleCount(const ScenarioOptions& o) {
  return std::llround(o.duration_s * o.sample_rate_hz);
}

int64_t ToNs(double t_s) { return std::llround(t_s * 1e9); }

// 0 -> 0, 1 -> 1 with zero slope at both ends; clamped outside.
double CosineRamp(double x) {
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  return 0.5 * (1.0 - std::cos(kPi * x));
}

// The set-point: a level that moves by cosine ramps, evaluated at non-decreasing times.
class SetpointProfile {
 public:
  struct Ramp {
    double start_s, duration_s, target_pa;
  };
  SetpointProfile(double initial_pa, std::vector<Ramp> ramps)
      : level_(initial_pa), ramps_(std::move(ramps)) {}
  double At(double t) {
    while (next_ < ramps_.size() && t >= ramps_[next_].start_s + ramps_[next_].duration_s) {
      level_ = ramps_[next_++].target_pa;
    }
    if (next_ < ramps_.size() && t > ramps_[next_].start_s) {
      const Ramp& r = ramps_[next_];
      return level_ + (r.target_pa - level_) * CosineRamp((t - r.start_s) / r.duration_s);
    }
    return level_;
  }

 private:
  double level_;
  std::vector<Ramp> ramps_;
  size_t next_ = 0;
};

// A random disturbance d(t) = sum_k a_k sin(2 pi f_k t + phi_k) + n(t), n an Ornstein-Uhlenbeck
// process with stationary std sigma and correlation time tau. It is generated on a fixed clock of
// kDisturbanceTickS (exact OU discretisation: n <- n e^(-dt/tau) + sigma sqrt(1 - e^(-2dt/tau)) N)
// and linearly interpolated in between, so a realisation depends on the seed and the time only,
// not on the sample rate or the internal step. Phases are drawn first, then one normal per tick.
class Disturbance {
 public:
  template <size_t N>
  Disturbance(const double (&frequencies_hz)[N], const double (&amplitudes)[N], double sigma,
              double tau_s, Random rng)
      : rng_(rng),
        decay_(std::exp(-kDisturbanceTickS / tau_s)),
        kick_(sigma * std::sqrt(-std::expm1(-2.0 * kDisturbanceTickS / tau_s))) {
    for (size_t k = 0; k < N; ++k) {
      sines_.push_back({2.0 * kPi * frequencies_hz[k], 2.0 * kPi * rng_.Uniform(), amplitudes[k]});
    }
    noise_ = sigma * rng_.Normal();  // start in the stationary distribution
    now_ = ValueAtTick(0);
    next_ = Advance(1);
  }
  // Times must not decrease between calls.
  double At(double t) {
    const double ticks = t / kDisturbanceTickS;
    while (ticks > static_cast<double>(tick_ + 1)) {
      ++tick_;
      now_ = next_;
      next_ = Advance(tick_ + 1);
    }
    return now_ + (next_ - now_) * (ticks - static_cast<double>(tick_));
  }

 private:
  struct Sine {
    double omega, phase, amplitude;
  };
  double ValueAtTick(int64_t k) const {
    const double t = static_cast<double>(k) * kDisturbanceTickS;
    double v = noise_;
    for (const Sine& s : sines_) v += s.amplitude * std::sin(s.omega * t + s.phase);
    return v;
  }
  double Advance(int64_t k) {
    noise_ = noise_ * decay_ + kick_ * rng_.Normal();
    return ValueAtTick(k);
  }

  Random rng_;
  double decay_, kick_;
  std::vector<Sine> sines_;
  double noise_ = 0.0;
  int64_t tick_ = 0;
  double now_ = 0.0, next_ = 0.0;
};

// First-order sensor lag, exactly discretised for an input held over the step.
class Lag {
 public:
  Lag(double time_constant_s, double step_s, double initial)
      : gain_(time_constant_s > 0.0 ? -std::expm1(-step_s / time_constant_s) : 1.0), y_(initial) {}
  void Advance(double x) { y_ += (x - y_) * gain_; }
  double value() const { return y_; }

 private:
  double gain_, y_;
};

class Sensor {
 public:
  Sensor(const SensorModel& model, double noise_scale, double duration_s, double step_s,
         double initial, Random rng)
      : lag_(model.time_constant_s, step_s, initial),
        std_start_(noise_scale * model.noise_std_start),
        std_slope_(noise_scale * (model.noise_std_end - model.noise_std_start) / duration_s),
        quantization_(model.quantization),
        rng_(rng) {}
  void Advance(double x) { lag_.Advance(x); }
  // The reading at time t: lagged value + noise (+ `extra_std` more) then quantised. Draws one
  // normal from this sensor's stream per call, whatever the std (so noise_scale = 0 keeps the
  // other streams aligned).
  // `std_factor` multiplies this sensor's own noise std (a noise burst; 1 leaves it exact).
  double Read(double t, double extra = 0.0, double std_factor = 1.0) {
    double y = lag_.value() + (std_start_ + std_slope_ * t) * std_factor * rng_.Normal() + extra;
    if (quantization_ > 0.0) y = quantization_ * std::round(y / quantization_);
    return y;
  }

 private:
  Lag lag_;
  double std_start_, std_slope_, quantization_;
  Random rng_;
};

// A fault's envelope: 0 outside (onset, end), a cosine ramp up over onset_ramp from the onset, 1,
// and a cosine ramp down over close_ramp ending exactly at the end.
double Envelope(double onset_s, double end_s, double onset_ramp_s, double close_ramp_s, double t) {
  if (t <= onset_s || t >= end_s) return 0.0;
  return CosineRamp((t - onset_s) / onset_ramp_s) *
         (1.0 - CosineRamp((t - (end_s - close_ramp_s)) / close_ramp_s));
}

double LeakEnvelope(const ScenarioOptions& o, double t) {
  return Envelope(o.leak_onset_s, o.leak_end_s, o.leak_onset_ramp_s, o.leak_close_ramp_s, t);
}

// Open fraction of the cooling channel's area at t: the product of every blockage's 1 - f e(t).
double InletAreaScale(const std::vector<Blockage>& blockages, double t) {
  double scale = 1.0;
  for (const Blockage& b : blockages) {
    scale *= 1.0 - b.area_fraction * Envelope(b.onset_s, b.end_s, b.onset_ramp_s, b.close_ramp_s, t);
  }
  return scale;
}

// The p_out sensor's drift offset at t, Pa: rate (t - onset) inside (onset, end), else 0.
double OutletDrift(const std::vector<OutletSensorDrift>& drifts, double t) {
  double offset = 0.0;
  for (const OutletSensorDrift& d : drifts) {
    if (t > d.onset_s && t < d.end_s) offset += d.rate_pa_per_s * (t - d.onset_s);
  }
  return offset;
}

// The factor on `channel`'s noise std at t: the product of the bursts on it that cover t.
double NoiseFactor(const std::vector<NoiseBurst>& bursts, std::string_view channel, double t) {
  double factor = 1.0;
  for (const NoiseBurst& b : bursts) {
    if (b.channel == channel && t >= b.start_s && t < b.start_s + b.duration_s) factor *= b.factor;
  }
  return factor;
}

double HeatLoad(const ScenarioOptions& o, double t) {
  const double ignition = o.startup_time_s + o.startup_ramp_s;
  return o.heat_load_w * CosineRamp((t - ignition) / kHeatRampS) *
         (1.0 - CosineRamp((t - o.stop_time_s) / kHeatRampS));
}

void AddLabel(Labels& labels, double start_s, double end_s, LabelKind kind, std::string name,
              int64_t last_ns) {
  const int64_t start = ToNs(start_s);
  if (start > last_ns) return;
  labels.push_back({start, std::min(ToNs(end_s), last_ns), kind, std::move(name)});
}

Labels MakeLabels(const ScenarioOptions& o, int64_t last_ns) {
  Labels labels;
  AddLabel(labels, o.startup_time_s, o.startup_time_s + o.startup_ramp_s + o.settle_s,
           LabelKind::kCommandedTransient, "start-up", last_ns);
  for (const SetpointChange& c : o.setpoint_changes) {
    AddLabel(labels, c.time_s, c.time_s + o.setpoint_change_ramp_s + o.settle_s,
             LabelKind::kCommandedTransient, "set-point change", last_ns);
  }
  AddLabel(labels, o.stop_time_s, o.duration_s, LabelKind::kCommandedTransient, "stop", last_ns);
  if (o.leak_fraction > 0.0) {
    AddLabel(labels, o.leak_onset_s, o.leak_end_s, LabelKind::kFault,
             std::string(FaultKindName(FaultKind::kLeak)), last_ns);
  }
  for (const Blockage& b : o.blockages) {
    AddLabel(labels, b.onset_s, b.end_s, LabelKind::kFault,
             std::string(FaultKindName(FaultKind::kBlockage)), last_ns);
  }
  for (const OutletSensorDrift& d : o.p_out_drifts) {
    AddLabel(labels, d.onset_s, d.end_s, LabelKind::kFault,
             std::string(FaultKindName(FaultKind::kSensorDrift)), last_ns);
  }
  for (const NoiseBurst& b : o.noise_bursts) {
    AddLabel(labels, b.start_s, b.start_s + b.duration_s, LabelKind::kNuisance, "noise_burst",
             last_ns);
  }
  std::stable_sort(labels.begin(), labels.end(), [](const LabelInterval& a, const LabelInterval& b) {
    return a.start_ns < b.start_ns;
  });
  return labels;
}

absl::Status CheckFaultTimes(absl::string_view field, double onset_s, double end_s, double ramps_s,
                             const ScenarioOptions& o) {
  if (absl::Status s = CheckRange(absl::StrCat(field, ".onset_s"), onset_s, 0.0, o.duration_s);
      !s.ok()) {
    return s;
  }
  return CheckAtLeast(absl::StrCat(field, ".end_s"), end_s, onset_s + ramps_s,
                      ramps_s > 0.0 ? "onset + opening and closing ramps" : "onset_s");
}

absl::Status CheckBlockage(absl::string_view field, const Blockage& b, const ScenarioOptions& o) {
  for (absl::Status s : {
           CheckPositive(absl::StrCat(field, ".area_fraction"), b.area_fraction, 0.9),
           CheckPositive(absl::StrCat(field, ".onset_ramp_s"), b.onset_ramp_s, 600.0),
           CheckPositive(absl::StrCat(field, ".close_ramp_s"), b.close_ramp_s, 600.0),
       }) {
    if (!s.ok()) return s;
  }
  return CheckFaultTimes(field, b.onset_s, b.end_s, b.onset_ramp_s + b.close_ramp_s, o);
}

absl::Status CheckDrift(absl::string_view field, const OutletSensorDrift& d,
                        const ScenarioOptions& o) {
  if (absl::Status s = CheckRange(absl::StrCat(field, ".rate_pa_per_s"), d.rate_pa_per_s, -1e6, 1e6);
      !s.ok()) {
    return s;
  }
  if (!(d.end_s > d.onset_s)) {
    return absl::InvalidArgumentError(absl::StrFormat("%s.end_s: must be > onset_s = %g, got %g",
                                                      field, d.onset_s, d.end_s));
  }
  return CheckFaultTimes(field, d.onset_s, d.end_s, 0.0, o);
}

absl::Status CheckBurst(absl::string_view field, const NoiseBurst& b, const ScenarioOptions& o) {
  const std::string_view channels[] = {kChannelInletPressure, kChannelOutletPressure,
                                       kChannelMassFlow, kChannelInletTemperature,
                                       kChannelOutletTemperature};
  if (std::find(std::begin(channels), std::end(channels), b.channel) == std::end(channels)) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, ".channel: must be one of p_in, p_out, q, t_in, t_out, got '", b.channel, "'"));
  }
  for (absl::Status s : {
           CheckRange(absl::StrCat(field, ".start_s"), b.start_s, 0.0, o.duration_s),
           CheckPositive(absl::StrCat(field, ".duration_s"), b.duration_s, 600.0),
           CheckRange(absl::StrCat(field, ".factor"), b.factor, 0.0, 1000.0),
       }) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace

std::string_view FaultKindName(FaultKind kind) {
  switch (kind) {
    case FaultKind::kLeak: return "leak";
    case FaultKind::kBlockage: return "blockage";
    case FaultKind::kSensorDrift: return "sensor_drift";
  }
  return "unknown";
}

std::optional<FaultKind> ParseFaultKind(std::string_view name) {
  for (FaultKind kind : {FaultKind::kLeak, FaultKind::kBlockage, FaultKind::kSensorDrift}) {
    if (name == FaultKindName(kind)) return kind;
  }
  return std::nullopt;
}

std::vector<ArmingStep> CommandedArming(const ScenarioOptions& o) {
  // The commanded transients' labelled intervals (as MakeLabels writes them), merged where they
  // overlap; the detectors are armed between them.
  std::vector<std::pair<double, double>> disarmed;
  disarmed.push_back({0.0, o.startup_time_s + o.startup_ramp_s + o.settle_s});
  for (const SetpointChange& c : o.setpoint_changes) {
    const double end = c.time_s + o.setpoint_change_ramp_s + o.settle_s;
    if (c.time_s <= disarmed.back().second) {
      disarmed.back().second = std::max(disarmed.back().second, end);
    } else {
      disarmed.push_back({c.time_s, end});
    }
  }
  std::vector<ArmingStep> steps;
  for (const auto& [start, end] : disarmed) {
    if (start >= o.stop_time_s) break;
    if (steps.empty() || steps.back().armed) steps.push_back({start, false});
    if (end < o.stop_time_s && end < o.duration_s) steps.push_back({end, true});
  }
  if (steps.back().armed && o.stop_time_s < o.duration_s) steps.push_back({o.stop_time_s, false});
  return steps;
}

absl::Status ValidateScenario(const ScenarioOptions& o) {
  const double startup_end = o.startup_time_s + o.startup_ramp_s;
  for (absl::Status s : {
           CheckPositive("duration_s", o.duration_s, 3600.0),
           CheckRange("sample_rate_hz", o.sample_rate_hz, 1.0, 1e5),
           CheckRange("internal_step_s", o.internal_step_s, 1e-7, 1e-3),
           CheckRange("setpoint_pa", o.setpoint_pa, kMinSetpointPa, kMaxSetpointPa),
           CheckRange("outlet_area_scale", o.outlet_area_scale, 0.1, 10.0),
           CheckRange("startup_time_s", o.startup_time_s, 0.0, 3600.0),
           CheckPositive("startup_ramp_s", o.startup_ramp_s, 600.0),
           CheckPositive("setpoint_change_ramp_s", o.setpoint_change_ramp_s, 600.0),
           CheckAtLeast("stop_time_s", o.stop_time_s, startup_end, "the end of the start-up ramp"),
           CheckPositive("stop_ramp_s", o.stop_ramp_s, 600.0),
           CheckRange("settle_s", o.settle_s, 0.0, 600.0),
           CheckRange("regulator_time_constant_s", o.regulator_time_constant_s, 0.0, 10.0),
           CheckRange("supply_ripple_scale", o.supply_ripple_scale, 0.0, 100.0),
           CheckRange("heat_load_w", o.heat_load_w, 0.0, 5e6),
           CheckRange("leak_fraction", o.leak_fraction, 0.0, 0.2),
           CheckRange("leak_onset_s", o.leak_onset_s, 0.0, 3600.0),
           CheckPositive("leak_onset_ramp_s", o.leak_onset_ramp_s, 600.0),
           CheckPositive("leak_close_ramp_s", o.leak_close_ramp_s, 600.0),
           CheckAtLeast("leak_end_s", o.leak_end_s,
                        o.leak_onset_s + o.leak_onset_ramp_s + o.leak_close_ramp_s,
                        "onset + opening and closing ramps"),
           CheckRange("leak_fluctuation_scale", o.leak_fluctuation_scale, 0.0, 10.0),
           CheckRange("leak_extra_p2_noise_pa", o.leak_extra_p2_noise_pa, 0.0, 1e7),
           CheckRange("noise_scale", o.noise_scale, 0.0, 1000.0),
           CheckSensor("p_in", o.p_in),
           CheckSensor("p_out", o.p_out),
           CheckSensor("q", o.q),
           CheckSensor("t_in", o.t_in),
           CheckSensor("t_out", o.t_out),
       }) {
    if (!s.ok()) return s;
  }
  const int64_t n = SampleCount(o);
  if (n < 2 || n > kMaxSamples) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "duration_s: duration_s * sample_rate_hz must give 2 to %d samples, got %d (%g s at %g Hz)",
        kMaxSamples, n, o.duration_s, o.sample_rate_hz));
  }
  double earliest = startup_end;
  for (size_t k = 0; k < o.setpoint_changes.size(); ++k) {
    const SetpointChange& c = o.setpoint_changes[k];
    const std::string field = absl::StrCat("setpoint_changes[", k, "]");
    if (absl::Status s = CheckAtLeast(absl::StrCat(field, ".time_s"), c.time_s, earliest,
                                      k == 0 ? "the end of the start-up ramp"
                                             : "the end of the previous change's ramp");
        !s.ok()) {
      return s;
    }
    if (c.time_s + o.setpoint_change_ramp_s > o.stop_time_s) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s.time_s: its ramp must end by stop_time_s = %g, got %g + %g", field, o.stop_time_s,
          c.time_s, o.setpoint_change_ramp_s));
    }
    if (absl::Status s = CheckRange(absl::StrCat(field, ".setpoint_pa"), c.setpoint_pa,
                                    kMinSetpointPa, kMaxSetpointPa);
        !s.ok()) {
      return s;
    }
    earliest = c.time_s + o.setpoint_change_ramp_s;
  }
  for (size_t k = 0; k < o.blockages.size(); ++k) {
    if (absl::Status s = CheckBlockage(absl::StrCat("blockages[", k, "]"), o.blockages[k], o);
        !s.ok()) {
      return s;
    }
  }
  for (size_t k = 0; k < o.p_out_drifts.size(); ++k) {
    if (absl::Status s = CheckDrift(absl::StrCat("p_out_drifts[", k, "]"), o.p_out_drifts[k], o);
        !s.ok()) {
      return s;
    }
  }
  for (size_t k = 0; k < o.noise_bursts.size(); ++k) {
    if (absl::Status s = CheckBurst(absl::StrCat("noise_bursts[", k, "]"), o.noise_bursts[k], o);
        !s.ok()) {
      return s;
    }
  }
  if (absl::StatusOr<CircuitSimulator> c =
          CircuitSimulator::Create(o.circuit, o.circuit.exhaust_pressure_pa);
      !c.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("circuit.", c.status().message()));
  }
  return absl::OkStatus();
}

absl::StatusOr<SimulatedRun> Simulate(const ScenarioOptions& o, const ProgressCallback& progress) {
  if (absl::Status s = ValidateScenario(o); !s.ok()) return s;

  CircuitParameters circuit = o.circuit;
  circuit.outlet_area_m2 *= o.outlet_area_scale;
  const double ambient = circuit.exhaust_pressure_pa;
  absl::StatusOr<CircuitSimulator> plant_or = CircuitSimulator::Create(circuit, ambient);
  if (!plant_or.ok()) return plant_or.status();
  CircuitSimulator plant = *std::move(plant_or);

  const int64_t samples = SampleCount(o);
  const double period = 1.0 / o.sample_rate_hz;
  // Substeps per sample: the smallest count whose step does not exceed internal_step_s (the
  // 1e-9 keeps 1 ms / 20 us at exactly 50 despite rounding).
  const int64_t substeps = std::max<int64_t>(
      1, static_cast<int64_t>(std::ceil(period / o.internal_step_s - 1e-9)));
  const double step_rate = o.sample_rate_hz * static_cast<double>(substeps);  // steps per second
  const double h = 1.0 / step_rate;

  std::vector<SetpointProfile::Ramp> ramps;
  ramps.push_back({o.startup_time_s, o.startup_ramp_s, o.setpoint_pa});
  for (const SetpointChange& c : o.setpoint_changes) {
    ramps.push_back({c.time_s, o.setpoint_change_ramp_s, c.setpoint_pa});
  }
  ramps.push_back({o.stop_time_s, o.stop_ramp_s, ambient});
  SetpointProfile setpoint(ambient, std::move(ramps));
  Lag regulator(o.regulator_time_constant_s, h, ambient);

  Disturbance ripple(kRippleFrequenciesHz, kRippleAmplitudesPa, kRippleNoiseStdPa,
                     kRippleNoiseTimeConstantS, Random::ForStream(o.seed, kStreamRipple));
  Disturbance leak_modulation(kLeakFrequenciesHz, kLeakAmplitudes, kLeakNoiseStd,
                              kLeakNoiseTimeConstantS, Random::ForStream(o.seed, kStreamLeak));
  const double leak_cda_full =
      o.leak_fraction * circuit.outlet_discharge_coefficient * circuit.outlet_area_m2;
  Random leak_extra_rng = Random::ForStream(o.seed, kStreamNoiseLeakExtra);

  const double t_supply = circuit.supply_temperature_k;
  Sensor p_in(o.p_in, o.noise_scale, o.duration_s, h, ambient,
              Random::ForStream(o.seed, kStreamNoiseInletPressure));
  Sensor p_out(o.p_out, o.noise_scale, o.duration_s, h, ambient,
               Random::ForStream(o.seed, kStreamNoiseOutletPressure));
  Sensor q(o.q, o.noise_scale, o.duration_s, h, 0.0, Random::ForStream(o.seed, kStreamNoiseMassFlow));
  Sensor t_in(o.t_in, o.noise_scale, o.duration_s, h, t_supply,
              Random::ForStream(o.seed, kStreamNoiseInletTemperature));
  Sensor t_out(o.t_out, o.noise_scale, o.duration_s, h, t_supply,
               Random::ForStream(o.seed, kStreamNoiseOutletTemperature));

  SimulatedRun run;
  Recording& rec = run.recording;
  rec.channel_names = {std::string(kChannelInletPressure), std::string(kChannelOutletPressure),
                       std::string(kChannelMassFlow), std::string(kChannelInletTemperature),
                       std::string(kChannelOutletTemperature)};
  rec.time_ns.reserve(samples);
  rec.columns.assign(rec.channel_names.size(), {});
  for (std::vector<double>& column : rec.columns) column.reserve(samples);
  run.true_leak_kg_s.reserve(samples);
  run.true_c.reserve(samples);
  run.true_p2.reserve(samples);
  run.true_b.reserve(samples);
  run.true_inlet_area_scale.reserve(samples);
  run.true_p_out_drift_pa.reserve(samples);

  const double ripple_per_gauge_pa = o.supply_ripple_scale / kRippleReferenceGaugePa;
  const int64_t progress_every = std::max<int64_t>(1, std::llround(o.sample_rate_hz));
  double p1 = ambient;
  double leak_envelope = 0.0;
  double inlet_area_scale = 1.0;
  int64_t step_index = 0;
  for (int64_t i = 0; i < samples; ++i) {
    if (i > 0) {
      for (int64_t k = 0; k < substeps; ++k) {
        const double t = static_cast<double>(++step_index) / step_rate;
        regulator.Advance(setpoint.At(t));
        p1 = regulator.value() +
             ripple.At(t) * ripple_per_gauge_pa * (regulator.value() - ambient);
        leak_envelope = LeakEnvelope(o, t);
        double leak_cda = 0.0;
        if (leak_envelope > 0.0) {
          const double m = 1.0 + o.leak_fluctuation_scale * leak_modulation.At(t);
          leak_cda = leak_cda_full * leak_envelope * std::max(0.0, m);
        }
        inlet_area_scale = InletAreaScale(o.blockages, t);
        plant.Step({p1, HeatLoad(o, t), leak_cda, inlet_area_scale}, h);
        p_in.Advance(p1);
        p_out.Advance(plant.p2_pa());
        q.Advance(plant.q_out_kg_s());
        t_in.Advance(plant.inlet_temperature_k());
        t_out.Advance(plant.outlet_temperature_k());
      }
    }
    const double t = static_cast<double>(i) / o.sample_rate_hz;
    rec.time_ns.push_back(std::llround(static_cast<double>(i) * 1e9 / o.sample_rate_hz));
    const double leak_noise_pa =
        o.noise_scale * o.leak_extra_p2_noise_pa * leak_envelope * leak_extra_rng.Normal();
    const double drift_pa = OutletDrift(o.p_out_drifts, t);
    const double p_out_extra = (o.leak_fraction > 0.0 ? leak_noise_pa : 0.0) + drift_pa;
    const auto& bursts = o.noise_bursts;
    rec.columns[0].push_back(p_in.Read(t, 0.0, NoiseFactor(bursts, kChannelInletPressure, t)));
    rec.columns[1].push_back(
        p_out.Read(t, p_out_extra, NoiseFactor(bursts, kChannelOutletPressure, t)));
    rec.columns[2].push_back(q.Read(t, 0.0, NoiseFactor(bursts, kChannelMassFlow, t)));
    rec.columns[3].push_back(t_in.Read(t, 0.0, NoiseFactor(bursts, kChannelInletTemperature, t)));
    rec.columns[4].push_back(t_out.Read(t, 0.0, NoiseFactor(bursts, kChannelOutletTemperature, t)));
    run.true_leak_kg_s.push_back(plant.q_leak_kg_s());
    run.true_c.push_back(plant.c());
    run.true_p2.push_back(plant.p2_pa());
    run.true_b.push_back(plant.b());
    run.true_inlet_area_scale.push_back(inlet_area_scale);
    run.true_p_out_drift_pa.push_back(drift_pa);
    if (progress && (i + 1) % progress_every == 0) {
      progress(static_cast<double>(i + 1) / static_cast<double>(samples));
    }
  }
  if (progress) progress(1.0);
  run.labels = MakeLabels(o, rec.time_ns.back());
  run.arming = CommandedArming(o);
  return run;
}

}  // namespace hotfire::sim
