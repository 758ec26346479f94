// RunMonitor: every detector watching one test run, fed one sample at a time.
//
// Created once from a RunConfig, which it validates (channels, detectors, arming schedule) with
// errors naming the field path. Then Step() takes each sample's raw channel values, converts them
// to SI once, applies the arming schedule, steps every detector and appends alarm events.
//
// Determinism: the outputs are a pure function of the configuration and the sequence of samples
// (and live SetArmed calls, in sample order): there are no clocks, no threads, no randomness,
// and no dependence on how a caller batches samples. Replaying a run's inputs reproduces its
// outputs bit for bit.
//
// Memory is fixed at creation (windows sized by theta); a server holds one RunMonitor per
// session. Movable value type; not thread-safe: one thread at a time.
#ifndef HOTFIRE_RUN_MONITOR_H_
#define HOTFIRE_RUN_MONITOR_H_

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/detector.h"
#include "hotfire/detector_output.h"
#include "hotfire/run_channels.h"
#include "hotfire/run_config.h"

namespace hotfire {

class RunMonitor {
 public:
  static constexpr int kMaxDetectors = 64;
  static constexpr int kMaxArmingCommands = 10'000;

  static absl::StatusOr<RunMonitor> Create(RunConfig config);

  // One sample. `raw`: one value per channel, in RunConfig::channels order and channel units.
  // `outputs`: detector_count() elements, overwritten. A time that does not increase is refused:
  // every detector reports kInputInvalid/kTimeNotIncreasing and nothing steps.
  void Step(int64_t t_ns, std::span<const double> raw, std::span<DetectorOutput> outputs,
            std::vector<AlarmEvent>* events);

  // A batch of samples: t_ns[i] with columns[c][i] for each channel c (packed arrays, as the
  // service receives them). Appends t_ns.size() * detector_count() outputs to `outputs`, sample
  // by sample (row-major). Exactly equivalent to calling Step for each sample in turn.
  void StepBatch(std::span<const int64_t> t_ns, std::span<const std::span<const double>> columns,
                 std::vector<DetectorOutput>* outputs, std::vector<AlarmEvent>* events);

  // Live arming (e.g. a command from the bench): applies from the next sample on.
  // detector == -1 means every detector. Out-of-range indices are ignored.
  void SetArmed(int detector, bool armed);

  // End of the run: closes open episodes. Step must not be called afterwards.
  void Finish(std::vector<AlarmEvent>* events);

  const RunConfig& config() const { return config_; }
  int channel_count() const { return channels_.size(); }
  int detector_count() const { return static_cast<int>(detectors_.size()); }
  const Detector& detector(int index) const { return detectors_[index]; }
  int DetectorIndex(std::string_view name) const;  // -1 if none
  int64_t samples() const { return samples_; }

 private:
  struct ScheduledArming {
    int64_t t_ns;
    int detector;  // -1: all
    bool armed;
  };

  RunMonitor(RunConfig config, RunChannels channels, std::vector<Detector> detectors,
             std::vector<ScheduledArming> schedule);
  void ApplyArming(int64_t t_ns);  // the scheduled commands due at t_ns
  int64_t NextArmingTime() const;  // of schedule_[next_arming_]; INT64_MAX when none is left

  RunConfig config_;
  RunChannels channels_;
  std::vector<Detector> detectors_;
  std::vector<ScheduledArming> schedule_;  // sorted by time, stable
  size_t next_arming_ = 0;
  int64_t next_arming_t_ns_ = 0;  // NextArmingTime(), kept so that Step compares one number
  std::vector<double> si_;   // this sample in SI, reused
  std::vector<double> raw_;  // this sample's raw values (StepBatch), reused
  int64_t samples_ = 0;
  int64_t last_t_ns_ = 0;
  bool finished_ = false;
};

}  // namespace hotfire

#endif  // HOTFIRE_RUN_MONITOR_H_
