#include "hotfire/run_monitor.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "hotfire/detector_kind.h"
#include "hotfire/run_length.h"

namespace hotfire {

namespace {

// cusum.target_false_alarms_per_hour > 0: lambda from CUSUM run-length theory (run_length.h), so
// one configuration keeps its promise at any sample rate. delta = t_det sigma is what the theory
// assumes, so the target needs a standard-deviation delta.
absl::Status ResolveLambda(DetectorConfig& detector, double sample_rate_hz, const std::string& field) {
  CusumConfig& cusum = detector.cusum;
  if (cusum.target_false_alarms_per_hour == 0.0 || !UsesCusum(KindOf(detector))) return absl::OkStatus();
  const std::string path = field + ".cusum.target_false_alarms_per_hour";
  if (detector.delta.method != DeltaMethod::kStandardDeviation) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": needs a standard-deviation delta (delta = t_det sigma is what the run-length "
                           "theory assumes); set lambda instead"));
  }
  // A bad t_det is reported by the detector's own validation, under delta.t_det.
  if (!(detector.delta.t_det > 0.0) || !std::isfinite(detector.delta.t_det)) return absl::OkStatus();
  if (!(cusum.residual_variance_ratio > 0.0) || !std::isfinite(cusum.residual_variance_ratio)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".cusum.residual_variance_ratio: must be > 0 and finite, got ",
                                                   cusum.residual_variance_ratio));
  }
  absl::StatusOr<double> lambda = LambdaForFalseAlarmRate(cusum.target_false_alarms_per_hour, sample_rate_hz,
                                                          detector.delta.t_det, cusum.residual_variance_ratio);
  if (!lambda.ok()) return absl::InvalidArgumentError(absl::StrCat(field, ".cusum.", lambda.status().message()));
  cusum.lambda = *lambda;
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<RunMonitor> RunMonitor::Create(RunConfig config) {
  if (!std::isfinite(config.sample_rate_hz) || config.sample_rate_hz <= 0 || config.sample_rate_hz > 1e6) {
    return absl::InvalidArgumentError(
        absl::StrCat("sample_rate_hz: must be in (0, 1e6], got ", config.sample_rate_hz));
  }
  absl::StatusOr<RunChannels> channels = RunChannels::Create(config);
  if (!channels.ok()) return channels.status();
  if (config.detectors.empty()) return absl::InvalidArgumentError("detectors: a run needs at least one detector");
  if (config.detectors.size() > static_cast<size_t>(kMaxDetectors)) {
    return absl::InvalidArgumentError(
        absl::StrCat("detectors: at most ", kMaxDetectors, " detectors, got ", config.detectors.size()));
  }
  std::vector<Detector> detectors;
  detectors.reserve(config.detectors.size());
  std::vector<std::string> names;  // of the detectors before the one being created
  for (size_t i = 0; i < config.detectors.size(); ++i) {
    const std::string field = absl::StrCat("detectors[", i, "]");
    for (size_t j = 0; j < i; ++j) {
      if (config.detectors[j].name == config.detectors[i].name) {
        return absl::InvalidArgumentError(absl::StrCat(field, ".name: '", config.detectors[i].name,
                                                       "' is already the name of detectors[", j, "]"));
      }
    }
    if (absl::Status s = ResolveLambda(config.detectors[i], config.sample_rate_hz, field); !s.ok()) return s;
    absl::StatusOr<Detector> detector =
        Detector::Create(config.detectors[i], static_cast<int>(i), *channels, field, names);
    if (!detector.ok()) return detector.status();
    detectors.push_back(*std::move(detector));
    names.push_back(config.detectors[i].name);
  }
  if (config.arming.size() > static_cast<size_t>(kMaxArmingCommands)) {
    return absl::InvalidArgumentError(
        absl::StrCat("arming: at most ", kMaxArmingCommands, " commands, got ", config.arming.size()));
  }
  std::vector<ScheduledArming> schedule;
  for (size_t i = 0; i < config.arming.size(); ++i) {
    const ArmingCommand& command = config.arming[i];
    int index = -1;
    if (!command.detector.empty()) {
      for (size_t d = 0; d < detectors.size(); ++d) {
        if (detectors[d].name() == command.detector) index = static_cast<int>(d);
      }
      if (index < 0) {
        return absl::InvalidArgumentError(
            absl::StrCat("arming[", i, "].detector: no detector named '", command.detector, "'"));
      }
    }
    schedule.push_back({command.t_ns, index, command.armed});
  }
  std::stable_sort(schedule.begin(), schedule.end(),
                   [](const ScheduledArming& a, const ScheduledArming& b) { return a.t_ns < b.t_ns; });
  return RunMonitor(std::move(config), *std::move(channels), std::move(detectors), std::move(schedule));
}

RunMonitor::RunMonitor(RunConfig config, RunChannels channels, std::vector<Detector> detectors,
                       std::vector<ScheduledArming> schedule)
    : config_(std::move(config)),
      channels_(std::move(channels)),
      detectors_(std::move(detectors)),
      schedule_(std::move(schedule)),
      si_(channels_.size(), 0.0),
      raw_(channels_.size(), 0.0) {
  next_arming_t_ns_ = NextArmingTime();
}

void RunMonitor::SetArmed(int detector, bool armed) {
  if (detector == -1) {
    for (Detector& d : detectors_) d.SetArmed(armed);
  } else if (detector >= 0 && detector < detector_count()) {
    detectors_[detector].SetArmed(armed);
  }
}

void RunMonitor::Step(int64_t t_ns, std::span<const double> raw, std::span<DetectorOutput> outputs,
                      std::vector<AlarmEvent>* events) {
  const bool first = samples_ == 0;
  if (!first && t_ns <= last_t_ns_) {
    for (int d = 0; d < detector_count(); ++d) outputs[d] = detectors_[d].Refuse(InputFault::kTimeNotIncreasing);
    return;
  }
  if (t_ns >= next_arming_t_ns_) [[unlikely]] ApplyArming(t_ns);
  channels_.ToSi(raw, si_);
  SampleView sample;
  sample.t_ns = t_ns;
  sample.dt_s = first ? 1.0 / config_.sample_rate_hz : static_cast<double>(t_ns - last_t_ns_) * 1e-9;
  sample.si = si_;
  sample.outputs = outputs;
  // Range-for over the detectors: begin and end pointers, no division of their byte distance
  // by sizeof(Detector) for the count.
  DetectorOutput* out = outputs.data();
  for (Detector& detector : detectors_) detector.StepInto(sample, events, out++);
  last_t_ns_ = t_ns;
  ++samples_;
}

void RunMonitor::ApplyArming(int64_t t_ns) {
  while (next_arming_ < schedule_.size() && schedule_[next_arming_].t_ns <= t_ns) {
    SetArmed(schedule_[next_arming_].detector, schedule_[next_arming_].armed);
    ++next_arming_;
  }
  next_arming_t_ns_ = NextArmingTime();
}

int64_t RunMonitor::NextArmingTime() const {
  return next_arming_ < schedule_.size() ? schedule_[next_arming_].t_ns : std::numeric_limits<int64_t>::max();
}

void RunMonitor::StepBatch(std::span<const int64_t> t_ns, std::span<const std::span<const double>> columns,
                           std::vector<DetectorOutput>* outputs, std::vector<AlarmEvent>* events) {
  const size_t first = outputs->size();
  outputs->resize(first + t_ns.size() * detectors_.size());
  for (size_t i = 0; i < t_ns.size(); ++i) {
    for (size_t c = 0; c < raw_.size(); ++c) raw_[c] = columns[c][i];
    Step(t_ns[i], raw_, std::span<DetectorOutput>(outputs->data() + first + i * detectors_.size(), detectors_.size()),
         events);
  }
}

void RunMonitor::Finish(std::vector<AlarmEvent>* events) {
  if (finished_) return;
  finished_ = true;
  for (Detector& d : detectors_) d.Finish(last_t_ns_, events);
}

int RunMonitor::DetectorIndex(std::string_view name) const {
  for (int d = 0; d < detector_count(); ++d) {
    if (detectors_[d].name() == name) return d;
  }
  return -1;
}

}  // namespace hotfire
