// A detector: one residual generator + one delta method (Eq. 8-11) + the two-sided CUSUM
// (Eq. 7); or a decision rule of its own (a redline's limits, a group's k-of-n vote); with its
// arming state and its alarm episodes. Its kind is named in detector_kind.h.
//
// Per sample it reports (DetectorOutput) the residual, delta, S1, S2, the two flags and its
// health. The order of a sample's decisions:
//  1. the residual generator steps (estimators keep running whether armed or not);
//  2. an invalid input (InputFault) holds everything: no delta step, no CUSUM step, no flag, the
//     episodes neither extend nor end; the fault is counted;
//  3. while the residual or the delta window warms up: no delta, S1 = S2 = 0, no flag;
//  4. while delta calibrates or the detector is disarmed: delta is computed, the sums are held
//     at 0 (so a commanded transient cannot pre-load them), no flag;
//  5. otherwise the CUSUM steps with this sample's residual and this sample's delta.
// Flags feed two EpisodeTrackers (one per direction), which emit AlarmEvents.
//
// A fault is a state (FaultHoldConfig, docs/design.md): with hold enabled, a sample whose previous
// sample had a flag up, or a sum above sum_fraction * lambda * delta, is held: the residual
// generator does not learn (references, the EKF's d, a multivariate model's update) and delta
// keeps its last value without taking the residual into its window; the CUSUM still steps. So a
// persistent fault keeps its flag, and the residual returns to nominal only when the fault ends.
// max_hold_samples > 0 bounds a hold: after that many consecutive held samples the detector is
// released and learns again (the change becomes the new normal and the flag drops) until the hold
// condition has been false for one sample. A hold begins only after settle_samples consecutive
// nominal monitoring samples (after arming, after a hold): a flag raised before is a change while
// the references settle, so it is not held. Disarmed samples are never held: a commanded
// transient is learned, so the references follow a set-point change that arming announced.
// While held, the sums drift by release_fraction * delta (hysteresis: the episode lasts while the
// residual stays that far off nominal); a sample on which the CUSUM's variance guard sees both sums
// build (a change of spread, not of mean: cusum.h) is not held, so delta adapts to a noise burst.
//
// arming_settle_samples (DetectorConfig): after the run starts armed and after each disarmed ->
// armed change, that many armed samples are stepped as in 4. (state kCalibrating: the references
// and delta learn the armed operating point, the sums are held at 0, no flag). A detector is never
// "monitoring, nominal" while it cannot yet tell a fault from its own start-up.
//
// trend_samples (DetectorConfig): the residual of a signal or RLS detector is compensated for its
// rolling-mean reference's lag under a slow drift (reference_trend.h: r - m, m learnt while not
// held) before delta and the CUSUM see it; the output's residual is the compensated one. Each
// arming starts the drift's estimate again.
//
// Value type: copyable, movable; not thread-safe. Step never allocates except when appending an
// alarm event (rare), and touches only *this (and, for a group, reads the sample's earlier outputs).
#ifndef HOTFIRE_DETECTOR_H_
#define HOTFIRE_DETECTOR_H_

#include <array>
#include <concepts>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/adaptive_delta.h"
#include "hotfire/alarm_episode.h"
#include "hotfire/cusum.h"
#include "hotfire/detector_kind.h"
#include "hotfire/detector_output.h"
#include "hotfire/ekf_residual.h"
#include "hotfire/group_vote.h"
#include "hotfire/multivariate_residual.h"
#include "hotfire/redline.h"
#include "hotfire/reference_trend.h"
#include "hotfire/residual_generator.h"
#include "hotfire/rls_residual.h"
#include "hotfire/run_channels.h"
#include "hotfire/run_config.h"
#include "hotfire/signal_residual.h"

namespace hotfire {

// What every residual generator meets (residual_generator.h): one sample in, a residual out,
// never failing; `learn` false while its detector holds a fault; physical flag names.
template <typename G>
concept ResidualGenerator = requires(G& generator, const G& constant, const SampleView& sample, bool learn) {
  { generator.Step(sample, learn) } -> std::same_as<ResidualSample>;
  { constant.flag_names() } -> std::convertible_to<FlagNames>;
};

class Detector {
 public:
  static constexpr size_t kMaxNameLength = 64;
  static constexpr size_t kMaxMeaningLength = 200;
  static constexpr int64_t kMaxArmingSettleSamples = 100'000'000;

  // `index` is the detector's position in the run (AlarmEvent::detector); `field` its config
  // path ("detectors[3]") for error messages; `earlier` the names of detectors[0 .. index-1]
  // (what a group may name).
  static absl::StatusOr<Detector> Create(const DetectorConfig& config, int index, const RunChannels& channels,
                                         std::string_view field, std::span<const std::string> earlier = {});

  DetectorOutput Step(const SampleView& sample, std::vector<AlarmEvent>* events);
  // The same, written to *output (what RunMonitor calls: no temporary output to copy).
  void StepInto(const SampleView& sample, std::vector<AlarmEvent>* events, DetectorOutput* output);
  // The output for a sample the run refused as a whole (its time did not increase): nothing
  // steps, the fault is counted.
  DetectorOutput Refuse(InputFault fault);
  // Closes open episodes at the end of the run (t_ns: the last sample's time).
  void Finish(int64_t t_ns, std::vector<AlarmEvent>* events);

  // A disarmed -> armed change starts DetectorConfig::arming_settle_samples of settling.
  void SetArmed(bool armed);
  bool armed() const { return armed_; }
  // Whether the last sample stepped was armed but settling after arming (arming_settle_samples):
  // not monitoring, sums held at 0, reported as kCalibrating.
  bool settling() const { return settling_; }
  DetectorKind kind() const { return kind_; }
  const std::string& name() const { return name_; }
  const FlagNames& flag_names() const { return flag_names_; }
  // How many samples had this input fault.
  int64_t input_fault_count(InputFault fault) const { return input_faults_[static_cast<int>(fault)]; }

 private:
  using Generator = std::variant<SignalResidual, PassthroughResidual, RlsResidual, EkfResidual, Redline,
                                 MultivariateResidual, GroupVote>;

  Detector(std::string name, DetectorKind kind, Generator generator, std::optional<AdaptiveDelta> delta,
           std::optional<Cusum> cusum, FaultHoldConfig hold, int index, int64_t merge_gap_ns);
  // StepInto for one residual generator, for a redline and for a group.
  template <ResidualGenerator G>
  void StepWith(G& generator, const SampleView& sample, std::vector<AlarmEvent>* events, DetectorOutput* output);
  void StepRedlineInto(const Redline& redline, const SampleView& sample, std::vector<AlarmEvent>* events,
                       DetectorOutput* output);
  void StepGroupInto(GroupVote& group, const SampleView& sample, std::vector<AlarmEvent>* events,
                     DetectorOutput* output);
  // Whether the sample after `out` is held (FaultHoldConfig), and the hold's bookkeeping.
  void UpdateHold(const DetectorOutput& out);
  // The episodes and the flag of a decided sample; writes out to *output.
  void FinishStep(int64_t t_ns, const DetectorOutput& out, std::vector<AlarmEvent>* events, DetectorOutput* output);
  DetectorOutput HeldOutput(InputFault fault);

  std::string name_;
  DetectorKind kind_;
  Generator generator_;
  std::optional<AdaptiveDelta> delta_;  // CUSUM kinds only
  std::optional<Cusum> cusum_;          // CUSUM kinds only
  std::optional<ReferenceTrend> trend_;  // DetectorConfig::trend_samples > 0
  FaultHoldConfig hold_;
  FlagNames flag_names_;
  EpisodeTracker s1_episodes_;
  EpisodeTracker s2_episodes_;
  bool armed_ = true;
  bool flagged_previous_ = false;
  bool holding_ = false;        // the next sample is held
  bool released_ = false;       // max_hold_samples reached: learning until the condition clears
  int64_t held_samples_ = 0;    // consecutive held samples so far
  int64_t nominal_samples_ = 0;  // consecutive monitoring samples without the hold condition
  int64_t arming_settle_samples_ = 0;
  int64_t settle_remaining_ = 0;  // armed samples of settling left
  bool settling_ = false;         // the last sample stepped was settling
  bool variance_change_ = false;  // the last CUSUM step's variance guard saw both sums build
  double last_delta_ = DetectorOutput::kNaN;
  bool last_at_floor_ = false;
  std::array<int64_t, kInputFaultCount> input_faults_{};
};

}  // namespace hotfire

#endif  // HOTFIRE_DETECTOR_H_
