// Plain-struct configuration of a monitored test run: its channels and its detectors.
//
// These structs are what hotfire::core consumes. People write the same information as JSON files
// read through the protobuf messages in proto/hotfire/v1/run_config.proto (the service carries the
// very same messages); hotfire::formats converts those messages into these structs, so the engine
// itself never sees protobuf.
//
// Units: every physical number here is SI (Pa, kg/s, s, K) unless a field's comment says
// otherwise. Window lengths are in samples: conversions from seconds happen before, using
// RunConfig::sample_rate_hz. Times are int64 nanoseconds on the recording's clock.
//
// Validation happens once, in RunMonitor::Create (run_monitor.h), which returns
// InvalidArgumentError naming the offending field with its path, e.g.
// "detectors[1].delta.theta_samples: must be >= 2, got 1". Nothing here is validated by itself.
//
// Value types; not thread-safe to mutate concurrently (plain data).
#ifndef HOTFIRE_RUN_CONFIG_H_
#define HOTFIRE_RUN_CONFIG_H_

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace hotfire {

// The part a channel plays in the water-circuit model of the paper (Eq. 1-6).
enum class ChannelRole {
  kOther = 0,           // any other measurement (vibration, voltage, ...): signal residuals, redlines
  kInletPressure = 1,   // P1, upstream of the cooling section
  kOutletPressure = 2,  // P2, in the cavity at the outlet of the section
  kMassFlow = 3,        // q, measured at the outlet of the section
  kTemperature = 4,     // water temperature
};

struct ChannelConfig {
  std::string name;   // column name in recordings; unique within a run
  std::string unit;   // see units.h for the accepted units; values are converted to SI on input
  bool gauge = false; // pressure measured relative to ambient: RunConfig::ambient_pressure_pa is added
  ChannelRole role = ChannelRole::kOther;
};

// Where a residual's reference value comes from.
enum class ReferenceKind {
  // Mean over the `reference_samples` samples that precede the current one (the current sample is
  // not part of its own reference). The paper's "average over the latest time interval".
  kRollingMean = 0,
  // Mean over the first `reference_samples` valid samples after skipping `reference_skip_samples`
  // valid samples, then frozen for the rest of the run (a calibration window).
  kCalibrationMean = 1,
};

struct ReferenceConfig {
  ReferenceKind kind = ReferenceKind::kRollingMean;
  int64_t reference_samples = 1000;
  int64_t reference_skip_samples = 0;  // kCalibrationMean only
};

// Residual r(t) = value(t) - reference(t) on any channel.
struct SignalResidualConfig {
  std::string channel;
  ReferenceConfig reference;
};

// The client computed the residual itself and sends it as a channel; r(t) = value(t).
struct PassthroughResidualConfig {
  std::string channel;
};

// Recursive least squares for c in q = c * q^0.125 * sqrt(P1 - P2) (Eq. 5), with forgetting.
// Residual r(t) = c_hat(t) - reference of c_hat (ReferenceConfig).
struct RlsResidualConfig {
  std::string inlet_pressure;   // P1 channel
  std::string outlet_pressure;  // P2 channel; empty: P2 is the constant below (e.g. atmospheric)
  double outlet_pressure_constant_pa = 101325.0;
  std::string mass_flow;        // q channel
  double forgetting_factor = 0.999;       // in (0, 1]; memory of about 1/(1-f) samples
  double initial_c = 0.0;                 // 0: start from the first valid sample, c0 = q / phi
  double initial_covariance = 1.0;        // P(0) on c, in (units of c)^2 scaled by phi^2
  double min_regressor = 1e-6;            // excitation threshold on phi = q^0.125 sqrt(P1-P2)
  double max_covariance = 1e3;            // the covariance is clamped to this bound (no wind-up)
  ReferenceConfig reference;
};

// What the extended Kalman filter reports as its residual.
enum class EkfResidualKind {
  // The paper's residual: predicted outlet pressure (before the measurement update) minus the
  // measured outlet pressure, in Pa.
  kPredictionMinusMeasurement = 0,
  // The same divided by the innovation's predicted standard deviation sqrt(S): unit-free, ~N(0,1).
  kNormalizedInnovation = 1,
  // d_hat(t) minus its reference (ReferenceConfig): the filter absorbs a slow leak into d.
  kParameterDeviation = 2,
};

// Extended Kalman filter on x = [P2, d] with the dynamics of Eq. (6); inputs P1, q; measures P2.
struct EkfResidualConfig {
  std::string inlet_pressure;
  std::string outlet_pressure;
  std::string mass_flow;
  double b = 0.0;                          // a^2 / V in 1/(m s), > 0
  double initial_d = 0.0;                  // 0: from the steady state of the first excited sample
  // With initial_d = 0, d0 is taken from the first valid sample whose regressor
  // phi = q^0.125 sqrt(P1 - P2) reaches this (the filter waits, uninitialised, before). A bench
  // at rest has phi made of sensor noise; set it to a fraction of the nominal phi (e.g. 10 %),
  // or give initial_d = b c from the circuit's design.
  double min_regressor = 0.0;
  double initial_p2_std_pa = 1e4;          // sqrt of P(0) on P2
  double initial_d_relative_std = 0.1;     // sqrt of P(0) on d, relative to |d0|
  double inlet_pressure_noise_pa = 100.0;  // std of the measured P1, carried through the model
  double mass_flow_noise_kg_s = 0.005;     // std of the measured q, carried through the model
  double outlet_pressure_noise_pa = 50.0;  // std of the P2 sensor: R = sigma^2
  double p2_process_noise_pa = 10.0;       // extra std per sample on P2 (model error)
  double d_relative_random_walk = 1e-5;    // std per sample of d's random walk, relative to |d0|
  // Backward-Euler sub-steps per sample, in [1, 64]. Keep 1 on sampled data: one step with the
  // inputs at the end of the sample keeps the cavity's lag to first order; sub-steps with inputs
  // held make the cavity settle within the sample (ekf.h, DiscreteEq6StepTest).
  int substeps = 1;
  EkfResidualKind residual = EkfResidualKind::kPredictionMinusMeasurement;
  ReferenceConfig reference;               // kParameterDeviation only
};

// A fixed redline on one channel: the baseline every comparison includes. Limits are in the
// channel's own unit, as benches write them. A NaN limit is "no limit on that side".
struct RedlineConfig {
  std::string channel;
  double low;
  double high;
};

enum class DeltaMethod {
  kStandardDeviation = 0,  // Eq. (8)-(9): t_det * population std of the window about its mean
  kMaxAbs = 1,             // Eq. (10)-(11): t_det * max |r| over the window
  kFixed = 2,              // a constant delta (the classical CUSUM): fixed_delta
};

struct DeltaConfig {
  DeltaMethod method = DeltaMethod::kStandardDeviation;
  int64_t theta_samples = 500;  // window length theta, >= 2
  double t_det = 3.0;           // > 0
  double alpha = 0.97;          // first-order filter of delta, in [0, 1)
  double fixed_delta = 0.0;     // kFixed only, > 0
  // Beyond the paper; each off by default so that the defaults reproduce it.
  int64_t guard_samples = 0;        // the window ends this many samples before the current one
  double floor = 0.0;               // delta_min: delta used = max(delta, floor)
  bool freeze_while_flagged = false;  // hold delta while a flag is up ...
  int64_t holdoff_samples = 0;        // ... and for this many samples after it drops
  int64_t calibration_samples = 0;    // > 0: learn delta over this many samples after warm-up, then freeze
};

struct CusumConfig {
  double lambda = 2.0;                  // decision S > lambda * delta, > 0
  bool restart_after_detection = false; // Page's CUSUM: sums restart at 0 after a flagged sample
  int64_t episode_merge_gap_ns = 0;     // flagged runs closer than this form one alarm episode
  // > 0: lambda is derived from this target instead (run_length.h): the false alarms per hour of
  // armed time that white Gaussian residuals would raise with this t_det at the run's sample rate.
  // Needs a standard-deviation or fixed delta; lambda is then ignored.
  double target_false_alarms_per_hour = 0.0;
  // > 0: S1 and S2 are capped at sum_cap * lambda * delta, so that a flag held up by a long fault
  // drops within about (sum_cap - 1) * lambda samples once the residual is back within delta.
  // 0: no cap (the paper's Eq. 7).
  double sum_cap = 0.0;
  // With target_false_alarms_per_hour: the residual's long-run variance over its variance
  // (run_length.h; 1 for white noise), measured on fault-free data by `hotfire tune`.
  double residual_variance_ratio = 1.0;
  // > 0: the variance guard (cusum.h), w samples. A flag is raised only once its sum has been above
  // lambda * delta for w consecutive samples while the opposite sum stayed at or below
  // lambda * delta / 2 on each of them. A mean change (a fault) drives one sum and leaves the other
  // at 0; a change of the residual's spread (a sensor-noise burst) drives both. 0: off (Eq. 7).
  int64_t variance_guard_samples = 0;
};

// A learned multivariate residual: a linear model of normal operation fitted on a calibration
// window of valid samples, then frozen (or slowly updated while nothing is flagged).
enum class MultivariateMethod {
  // r = x_target - (beta_0 + beta' x_others): the target channel minus what the other channels
  // predict, by least squares on the calibration window. Signed, in the target's SI unit.
  kRegression = 0,
  // r = squared prediction error (Q statistic) of the standardised sample off the principal
  // subspace of the calibration window, minus its calibration mean. Unit-free.
  kPcaSpe = 1,
};

struct MultivariateResidualConfig {
  std::vector<std::string> channels;       // the model's channels, >= 2 (kRegression: the target among them)
  MultivariateMethod method = MultivariateMethod::kRegression;
  std::string target;                      // kRegression: the predicted channel
  int64_t calibration_samples = 1000;      // valid samples the model is fitted on
  int64_t calibration_skip_samples = 0;    // valid samples skipped first (start-up)
  double ridge = 1e-6;                     // ridge on the standardised normal equations, >= 0
  double variance_fraction = 0.99;         // kPcaSpe: principal components kept, in (0, 1)
  // 1: the model is frozen after calibration. In (0, 1): mean and covariance keep updating with
  // this forgetting factor on samples the detector does not hold (no flag, sums low).
  double update_forgetting_factor = 1.0;
};

// k-of-n over detectors defined earlier in the run: flagged while at least k members have had a
// flag up within the last coincidence_samples samples. A decision rule, like the redline.
struct GroupConfig {
  std::vector<std::string> members;  // detector names, each defined before the group; >= 1, unique
  int k = 1;                         // in [1, members.size()]; 1 is an OR
  int64_t coincidence_samples = 1;   // >= 1: a member's flag counts this many samples (1: this sample)
};

// What a flag does to the detector's own learning: a fault is a state, not an edge
// (docs/design.md). While held, the residual's reference and delta do not learn, so a persistent
// fault stays visible for as long as it lasts.
struct FaultHoldConfig {
  bool enabled = false;
  // The detector holds on a sample whose previous sample had a flag up or had
  // max(S1, S2) > sum_fraction * lambda * delta (a fault building up), in [0, 1].
  double sum_fraction = 0.5;
  // > 0: after this many consecutive held samples the detector learns again (a change it cannot
  // tell from a new operating point); 0: it holds for as long as the fault lasts.
  int64_t max_hold_samples = 0;
  // A hold can only begin once the detector has been monitoring without a flag or building sums
  // for this many consecutive samples (after arming, after a hold): a flag raised before is a
  // change while the references settle, not a departure from an established nominal, and holding
  // it would freeze an unsettled reference for the rest of the run.
  int64_t settle_samples = 1000;
  // Hysteresis, in (0, 1]: while held, the sums subtract release_fraction * delta instead of delta
  // (Eq. 7's drift; the decision is still S > lambda * delta), so a fault that started an episode
  // keeps it while the residual stays more than release_fraction * delta off nominal. 1: as Eq. 7.
  double release_fraction = 1.0;
};

struct DetectorConfig {
  std::string name;  // unique within a run; [A-Za-z0-9_.-], at most 64 characters
  std::variant<SignalResidualConfig, PassthroughResidualConfig, RlsResidualConfig,
               EkfResidualConfig, RedlineConfig, MultivariateResidualConfig, GroupConfig>
      kind;
  DeltaConfig delta;   // unused by redlines and groups
  CusumConfig cusum;   // a redline or a group uses only episode_merge_gap_ns
  FaultHoldConfig hold;
  // CUSUM detectors: after the run starts armed and after every disarmed -> armed change, this many
  // armed samples in which the detector is not yet monitoring (state kCalibrating: delta and the
  // references learn, the sums are held at 0, no flag), so the references settle on the armed
  // operating point before anything is decided. 0: monitoring from the first armed sample.
  int64_t arming_settle_samples = 0;
  // Signal and RLS detectors with a rolling-mean reference: > 0 subtracts from the residual its
  // slow mean over this many samples (the reference's lag under a slow drift, reference_trend.h),
  // learnt only while the detector does not hold a fault. 0: off, the residual as Eq. (5).
  int64_t trend_samples = 0;
  // What each flag means to the people reading it ("leak or blockage upstream"); empty: the
  // kind's flag names. At most 200 characters each.
  std::string s1_meaning;
  std::string s2_meaning;
};

// A commanded change of arming at a time: from the first sample with time >= t_ns on, the
// detector (or every detector when `detector` is empty) is armed or disarmed.
struct ArmingCommand {
  int64_t t_ns = 0;
  std::string detector;
  bool armed = true;
};

struct RunConfig {
  std::string run_id;
  double sample_rate_hz = 1000.0;           // nominal; converts seconds into samples
  double ambient_pressure_pa = 101325.0;    // added to gauge pressures
  std::vector<ChannelConfig> channels;
  std::vector<DetectorConfig> detectors;
  std::vector<ArmingCommand> arming;        // applied in time order
};

}  // namespace hotfire

#endif  // HOTFIRE_RUN_CONFIG_H_
