// Evaluates one threshold setting (DeltaConfig + CusumConfig) of a detector on its stored
// residual (residual_series.h): only AdaptiveDelta (Eq. 8-11) and Cusum (Eq. 7) step, in exactly
// the order Detector::StepWith uses (detector.h), so the flags are bit-identical to running the
// whole detector (tests/tune/candidate_evaluator_test.cc holds it to that).
//
// What the search needs from one pass:
// - false-alarm episodes on fault-free data for a whole grid of lambda values at once. Without
//   restart_after_detection and freeze_while_flagged the sums and delta do not depend on lambda
//   (the flags feed nothing back), so one pass gives the flags of every lambda: a run of samples
//   with S > lambda * delta is counted as an episode per direction (the merge gap is not applied
//   here, so the count is an upper bound of the episodes; EvaluateExact applies it);
// - delays of design faults (a step or a ramp added to the residual from a sample on): the pass
//   keeps a copy of the replay's state before each injection position, and a delay run restarts
//   from that copy for at most `horizon` samples.
// The CUSUM sum cap and the fault hold (CusumConfig::sum_cap, FaultHoldConfig) are not built in
// the core yet and are not modelled.
//
// Units: residual unit for delta, sums and fault sizes (ramps per second); times in ns; delays in
// s. Value types; not thread-safe, but independent instances may run on different threads.
#ifndef HOTFIRE_TUNE_CANDIDATE_EVALUATOR_H_
#define HOTFIRE_TUNE_CANDIDATE_EVALUATOR_H_

#include <cstdint>
#include <limits>
#include <span>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/adaptive_delta.h"
#include "hotfire/cusum.h"
#include "hotfire/run_config.h"
#include "hotfire/tune/residual_series.h"

namespace hotfire::tune {

// AdaptiveDelta + Cusum stepped on stored residuals as Detector::StepWith steps them.
class DecisionReplay {
 public:
  struct Decision {
    double delta;   // NaN until ready
    double s1, s2;  // 0 unless monitoring
    bool flag_s1, flag_s2;
    bool monitoring;  // armed, valid, delta ready and not calibrating: the CUSUM stepped
  };

  // Validates through AdaptiveDelta::Create and Cusum::Create (their messages, prefixed "delta."
  // and "cusum.").
  static absl::StatusOr<DecisionReplay> Create(const DeltaConfig& delta, const CusumConfig& cusum);

  // Detector::StepWith after the generator: kHeld touches nothing (the decision is all down).
  Decision Step(SampleUse use, double r, bool armed) {
    Decision out{DetectorOutputNaN(), 0.0, 0.0, false, false, false};
    if (use == SampleUse::kHeld) return out;
    if (use == SampleUse::kAvailable) {
      const DeltaStep d = delta_.Step(r, flagged_previous_);
      if (d.ready) {
        out.delta = d.delta;
        if (d.calibrating || !armed) {
          cusum_.Reset();
        } else {
          const CusumStep c = cusum_.Step(r, d.delta);
          out.s1 = c.s1;
          out.s2 = c.s2;
          out.flag_s1 = c.flag_s1;
          out.flag_s2 = c.flag_s2;
          out.monitoring = true;
        }
      }
    }
    flagged_previous_ = out.flag_s1 || out.flag_s2;
    return out;
  }

  const CusumConfig& cusum_config() const { return cusum_.config(); }
  const DeltaConfig& delta_config() const { return delta_.config(); }
  // Whether flags feed back into delta or the sums (restart, freeze): then lambda matters to the
  // sums and a lambda grid needs one pass per lambda.
  bool FlagsFeedBack() const;

 private:
  DecisionReplay(AdaptiveDelta delta, Cusum cusum) : delta_(std::move(delta)), cusum_(std::move(cusum)) {}
  static double DetectorOutputNaN() { return std::numeric_limits<double>::quiet_NaN(); }

  AdaptiveDelta delta_;
  Cusum cusum_;
  bool flagged_previous_ = false;
};

// Every sample's two flags for one setting over one series (what RunMonitor would report).
struct Flags {
  std::vector<uint8_t> s1, s2;
};
absl::StatusOr<Flags> EvaluateFlags(const ResidualSeries& series, const DeltaConfig& delta, const CusumConfig& cusum);

// The exact false-alarm count of one setting: alarm episodes (EpisodeTracker, with the merge gap)
// of both directions, over the monitoring samples.
struct ExactRun {
  int64_t episodes = 0;
  int64_t monitoring_samples = 0;
  std::vector<double> deltas;  // delta of every monitoring sample (for the floor's choice)
};
absl::StatusOr<ExactRun> EvaluateExact(const ResidualSeries& series, const DeltaConfig& delta, const CusumConfig& cusum,
                                       bool keep_deltas = false);

// A design fault: residual + size for a step, residual + size * (t - t0) in seconds for a ramp,
// from the injection sample on; its sign gives the direction whose flag counts.
struct DesignFault {
  enum class Shape : uint8_t { kStep, kRamp };
  Shape shape = Shape::kStep;
  double size = 0.0;  // residual unit (step) or residual unit per s (ramp); sign = direction
};

// One pass over a fault-free series for a setting whose flags do not feed back (FlagsFeedBack()
// false; InvalidArgumentError otherwise): per lambda of the ascending grid, the flagged runs of
// each direction, and a copy of the replay's state before each of `positions` (sample indices,
// ascending; a position whose sample is not monitoring is dropped).
class FaultFreePass {
 public:
  static absl::StatusOr<FaultFreePass> Run(const ResidualSeries& series, const DeltaConfig& delta,
                                           const CusumConfig& cusum, std::span<const double> lambdas,
                                           std::span<const int64_t> positions);

  const std::vector<int64_t>& runs_per_lambda() const { return runs_; }
  int64_t monitoring_samples() const { return monitoring_samples_; }
  int64_t injection_count() const { return static_cast<int64_t>(snapshots_.size()); }

  // Delay in s from the injection sample to the first sample flagged in the fault's direction at
  // `lambda`: +infinity when none within `horizon_samples` (or before the series ends); NaN when
  // the injection is skipped because the fault-free sums were above lambda * delta on the sample
  // before it (an alarm already up).
  double Delay(int64_t injection, const DesignFault& fault, double lambda, int64_t horizon_samples) const;

 private:
  struct Snapshot {
    int64_t position;
    DecisionReplay replay;              // state before the position's sample
    DecisionReplay::Decision previous;  // the decision of the sample before it
  };
  FaultFreePass(const ResidualSeries& series) : series_(&series) {}

  const ResidualSeries* series_;
  std::vector<int64_t> runs_;
  int64_t monitoring_samples_ = 0;
  std::vector<Snapshot> snapshots_;
};

}  // namespace hotfire::tune

#endif  // HOTFIRE_TUNE_CANDIDATE_EVALUATOR_H_
