// Chooses each CUSUM detector's settings (t_det, theta, alpha, lambda, delta floor; for RLS also
// the forgetting factor and reference window) from fault-free recordings, for a target rate of
// false alarms per hour of armed time, and among the settings that meet it the one with the
// shortest detection delay of a design step and ramp injected into the residual. docs/tuning.md
// explains the method for bench engineers; the steps, in order:
//
// 1. Each residual generator setting runs ONCE over every recording (RecordResidual); all
//    threshold candidates replay only delta + CUSUM over the stored residual (candidate_evaluator.h).
// 2. Per candidate (t_det x theta x alpha grid), one fault-free pass counts false-alarm runs for a
//    whole lambda grid. lambda is the larger of
//    - lambda_theory = LambdaForFalseAlarmRate(target / c, f_s, t_det, v) (run_length.h), v the
//      residual's long-run variance ratio and c >= 1 the calibration factor: the largest ratio of
//      the empirical rate to the theory's at the three largest grid lambdas with >= 10 alarms in
//      the data (where alarms are frequent enough to count). The theory is thus checked against
//      the data where the data can check it, and only made more cautious by it;
//    - lambda_data: the smallest grid lambda from which on the data's empirical rate is <= target.
// 3. The design faults (DesignSizes) are injected at `injections` positions of the armed data,
//    alternating in sign; the objective is the mean delay of the step plus that of the ramp
//    (a miss within the 2 s horizon counts as 4 s). The best candidate wins; for RLS a second
//    stage tries the generator grid with the three best threshold candidates.
// 4. The winner gets a delta floor (the 1st percentile of its delta over the armed fault-free
//    data, so it guards against a collapsing delta without moving the false-alarm rate), then is
//    checked exactly (EpisodeTracker with the merge gap) and by a moving-block bootstrap of the
//    locally standardised residual (block_bootstrap.h): `bootstrap_replicates` resamples, 5-95 %
//    interval.
// 5. Refusal (DetectorTuning::refusal set, no configuration should be written), naming how much
//    data would be needed: fewer than min_monitoring_s armed seconds; a target more than
//    max_extrapolation times below the smallest rate the data resolve (10 alarms in the armed
//    time); or an empirical rate above the target by more than the bootstrap half-width at every
//    one of the five best candidates.
//
// Thread-safety: Tune is a pure function of its arguments; it runs `threads` worker threads of
// its own and shares nothing else.
#ifndef HOTFIRE_TUNE_TUNER_H_
#define HOTFIRE_TUNE_TUNER_H_

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/recording.h"
#include "hotfire/run_config.h"

namespace hotfire::tune {

// The fields `--keep` can hold as given ("t_det", or "detector_name:t_det" for one detector).
inline constexpr const char* kTunableFields[] = {
    "t_det", "lambda", "theta", "alpha", "floor", "method", "forgetting_factor", "reference"};

struct TuneOptions {
  double target_false_alarms_per_hour = 1.0;
  // Design fault sizes in the residual's SI unit, by detector name; "" applies to every detector
  // without its own. Absent: kDefaultStepSigmas / kDefaultRampSigmasPerS times the residual's std.
  std::map<std::string, double> design_step;
  std::map<std::string, double> design_ramp_per_s;
  std::set<std::string> keep;  // entries of kTunableFields, optionally "name:" prefixed
  int bootstrap_replicates = 30;
  uint64_t seed = 1;
  int threads = 2;
  int injections = 40;
  double horizon_s = 2.0;
  double min_monitoring_s = 30.0;
  double max_extrapolation = 1000.0;
  std::vector<double> t_det_grid = {0.5, 1.0, 1.5, 2.0, 3.0};
  std::vector<double> theta_s_grid = {0.2, 0.5, 1.0, 2.0};
  std::vector<double> alpha_grid = {0.97, 0.995};
  std::vector<double> forgetting_grid = {0.5, 0.9, 0.99, 0.999};
  std::vector<double> reference_s_grid = {0.25, 0.5, 1.0, 2.0};
};

inline constexpr double kDefaultStepSigmas = 2.0;
inline constexpr double kDefaultRampSigmasPerS = 2.0;

// The smallest fault of a shape (in the residual's unit, per s for a ramp) that >= 90 % of the
// injections flag within the deadline; NaN when 100 residual std do not.
struct MinimumDetectable {
  double step_within_0_5_s = 0.0;
  double step_within_2_s = 0.0;
  double ramp_within_0_5_s = 0.0;
  double ramp_within_2_s = 0.0;
};

struct DetectorTuning {
  std::string name;
  int index = 0;            // in RunConfig::detectors
  std::string kind;         // "rls", "ekf", "signal", "passthrough"
  bool tuned = false;       // false: skipped (skip_reason) or refused (refusal)
  std::string skip_reason;  // redline, kinds the core does not build yet
  std::string refusal;      // the data cannot support the target: why, and what data would
  // The chosen settings (the base's where kept).
  DeltaConfig delta;
  CusumConfig cusum;
  std::optional<double> forgetting_factor;   // RLS
  std::optional<int64_t> reference_samples;  // RLS
  // Evidence.
  double residual_std = 0.0;    // armed, available residual, residual unit
  double variance_ratio = 1.0;  // long-run variance ratio v (run_length.h)
  int64_t bartlett_lag = 0;
  double monitoring_hours = 0.0;   // armed, valid, delta ready
  int64_t empirical_episodes = 0;  // at the chosen setting, merge gap applied
  double empirical_rate_per_hour = 0.0;
  double theory_rate_per_hour = 0.0;    // Gaussian theory with v, at the chosen lambda
  double calibration_factor = 1.0;      // c of step 2
  double promised_rate_per_hour = 0.0;  // c * theory
  double lambda_theory = 0.0;
  double lambda_data = 0.0;
  double bootstrap_mean = 0.0;
  double bootstrap_low = 0.0;   // 5 %
  double bootstrap_high = 0.0;  // 95 %
  int bootstrap_replicates = 0;
  int64_t bootstrap_block_samples = 0;
  bool theory_based = false;  // armed time < 1 / target: the promise rests on the theory
  double design_step = 0.0;
  double design_ramp_per_s = 0.0;
  double mean_step_delay_s = 0.0;  // at the design sizes; misses count as 2 x horizon
  double mean_ramp_delay_s = 0.0;
  MinimumDetectable minimum;
  int candidates = 0;          // threshold candidates evaluated
  int generator_settings = 0;  // residual generator runs
  std::vector<std::string> notes;
};

struct TuneResult {
  double target_false_alarms_per_hour = 0.0;
  double sample_rate_hz = 0.0;
  std::vector<DetectorTuning> detectors;  // one per detector of the base, in order (redlines skipped)
  bool AnyRefused() const;
};

// `recordings` are fault-free runs of the bench, `names` their sources (for messages). Errors:
// InvalidArgumentError naming the option ("target_false_alarms_per_hour: must be > 0 ...",
// "keep: 'x' is not one of t_det, lambda, ...") or a recording that does not fit the config.
absl::StatusOr<TuneResult> Tune(const RunConfig& base, std::span<const Recording> recordings,
                                std::span<const std::string> names, const TuneOptions& options);

}  // namespace hotfire::tune

#endif  // HOTFIRE_TUNE_TUNER_H_
