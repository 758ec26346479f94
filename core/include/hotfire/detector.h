// A detector: one residual generator + one delta method (Eq. 8-11) + the two-sided CUSUM
// (Eq. 7), or a redline; with its arming state and its alarm episodes.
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
// Value type: copyable, movable; not thread-safe. Step never allocates except when appending an
// alarm event (rare), and touches only *this.
#ifndef HOTFIRE_DETECTOR_H_
#define HOTFIRE_DETECTOR_H_

#include <array>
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
#include "hotfire/detector_output.h"
#include "hotfire/ekf_residual.h"
#include "hotfire/redline.h"
#include "hotfire/residual_generator.h"
#include "hotfire/rls_residual.h"
#include "hotfire/run_channels.h"
#include "hotfire/run_config.h"
#include "hotfire/signal_residual.h"

namespace hotfire {

class Detector {
 public:
  static constexpr size_t kMaxNameLength = 64;

  // `index` is the detector's position in the run (AlarmEvent::detector); `field` its config
  // path ("detectors[3]") for error messages.
  static absl::StatusOr<Detector> Create(const DetectorConfig& config, int index, const RunChannels& channels,
                                         std::string_view field);

  DetectorOutput Step(const SampleView& sample, std::vector<AlarmEvent>* events);
  // The same, written to *output (what RunMonitor calls: no temporary output to copy).
  void StepInto(const SampleView& sample, std::vector<AlarmEvent>* events, DetectorOutput* output);
  // The output for a sample the run refused as a whole (its time did not increase): nothing
  // steps, the fault is counted.
  DetectorOutput Refuse(InputFault fault);
  // Closes open episodes at the end of the run (t_ns: the last sample's time).
  void Finish(int64_t t_ns, std::vector<AlarmEvent>* events);

  void SetArmed(bool armed) { armed_ = armed; }
  bool armed() const { return armed_; }
  const std::string& name() const { return name_; }
  const FlagNames& flag_names() const { return flag_names_; }
  // How many samples had this input fault.
  int64_t input_fault_count(InputFault fault) const { return input_faults_[static_cast<int>(fault)]; }

 private:
  using Generator = std::variant<SignalResidual, PassthroughResidual, RlsResidual, EkfResidual, Redline>;

  Detector(std::string name, Generator generator, std::optional<AdaptiveDelta> delta, std::optional<Cusum> cusum,
           int index, int64_t merge_gap_ns);
  DetectorOutput StepRedline(const Redline& redline, const SampleView& sample);
  // StepInto for one residual generator (any but a redline), and for a redline.
  template <typename ResidualGenerator>
  void StepWith(ResidualGenerator& generator, const SampleView& sample, std::vector<AlarmEvent>* events,
                DetectorOutput* output);
  void StepRedlineInto(const Redline& redline, const SampleView& sample, std::vector<AlarmEvent>* events,
                       DetectorOutput* output);
  // The episodes and the flag of a decided sample; writes out to *output.
  void FinishStep(int64_t t_ns, const DetectorOutput& out, std::vector<AlarmEvent>* events, DetectorOutput* output);
  DetectorOutput HeldOutput(InputFault fault);

  std::string name_;
  Generator generator_;
  std::optional<AdaptiveDelta> delta_;  // absent for a redline
  std::optional<Cusum> cusum_;          // absent for a redline
  FlagNames flag_names_;
  EpisodeTracker s1_episodes_;
  EpisodeTracker s2_episodes_;
  bool armed_ = true;
  bool flagged_previous_ = false;
  double last_delta_ = DetectorOutput::kNaN;
  std::array<int64_t, kInputFaultCount> input_faults_{};
};

}  // namespace hotfire

#endif  // HOTFIRE_DETECTOR_H_
