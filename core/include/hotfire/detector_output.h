// What a detector reports for every sample: its residual, delta, CUSUM sums, flags and health.
//
// Flags are named for the direction of the residual: flag_s1 is S1 > lambda*delta (the residual
// persistently above +delta), flag_s2 is S2 > lambda*delta (persistently below -delta). What that
// means physically depends on the residual (see Detector::FlagNames): for the Kalman residual
// "prediction minus measurement", S1 is "measured outlet pressure below the model".
//
// Plain value types.
#ifndef HOTFIRE_DETECTOR_OUTPUT_H_
#define HOTFIRE_DETECTOR_OUTPUT_H_

#include <cstdint>
#include <limits>
#include <string_view>

namespace hotfire {

// Whether the detector was watching on this sample. Only kMonitoring can raise a flag: a
// detector that is not monitoring must never read as "no fault".
enum class DetectorState : uint8_t {
  kWarmingUp = 0,     // estimator, reference or delta window not filled yet: no delta, no flag
  kCalibrating = 1,   // delta is being learned (DeltaConfig::calibration_samples): no flag
  kMonitoring = 2,    // armed and valid: flags are decisions
  kDisarmed = 3,      // commanded off (a transient): estimators run, sums held at 0, no flag
  kInputInvalid = 4,  // this sample's inputs were unusable: state held, no flag (InputFault says why)
};

// Why a sample's inputs were unusable for a detector. Counted, never undefined behaviour.
enum class InputFault : uint8_t {
  kNone = 0,
  kNotFinite = 1,             // NaN or Inf in a channel the detector reads
  kNegativePressureDrop = 2,  // P1 < P2: the model's sqrt(P1 - P2) is undefined
  kNonPositiveFlow = 3,       // q <= 0: q^0.125 undefined or no information
  kTimeNotIncreasing = 4,     // the sample's time is not after the previous one
};
inline constexpr int kInputFaultCount = 5;

std::string_view DetectorStateName(DetectorState state);  // "warming_up", "monitoring", ...
std::string_view InputFaultName(InputFault fault);        // "none", "not_finite", ...

struct DetectorOutput {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

  double residual = kNaN;  // r(t); NaN when not available (estimator warm-up, invalid input)
  double delta = kNaN;     // delta(t) used for this sample's decision; NaN during warm-up
  double s1 = 0.0;         // CUSUM sums, Eq. (7)
  double s2 = 0.0;
  bool flag_s1 = false;    // S1 > lambda * delta
  bool flag_s2 = false;    // S2 > lambda * delta
  bool delta_at_floor = false;  // delta was raised to DeltaConfig::floor
  DetectorState state = DetectorState::kWarmingUp;
  InputFault input_fault = InputFault::kNone;
  // Health and estimates, NaN where they do not apply:
  double estimate = kNaN;    // c_hat (RLS), predicted P2 (EKF), reference (signal), value (redline)
  double nis = kNaN;         // EKF normalised innovation squared, innovation^2 / S
  double covariance = kNaN;  // RLS covariance of c_hat, or EKF variance of d_hat
};

enum class FlagDirection : uint8_t { kS1 = 1, kS2 = 2 };

// The start or end of an alarm episode: a run of flagged samples in one direction, with runs
// closer than CusumConfig::episode_merge_gap_ns merged. Episodes are decided sample by sample,
// so they do not depend on how the samples were batched.
struct AlarmEvent {
  enum class Kind : uint8_t { kRaised = 1, kCleared = 2 };
  Kind kind = Kind::kRaised;
  int detector = 0;        // index into RunConfig::detectors
  FlagDirection direction = FlagDirection::kS1;
  int64_t start_ns = 0;    // time of the episode's first flagged sample
  int64_t end_ns = 0;      // kCleared: time of its last flagged sample; kRaised: == start_ns
  int64_t decided_ns = 0;  // time of the sample on which this event was decided
};

}  // namespace hotfire

#endif  // HOTFIRE_DETECTOR_OUTPUT_H_
