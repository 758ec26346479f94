#include "hotfire/tune/residual_series.h"

#include <cmath>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "hotfire/run_monitor.h"

namespace hotfire::tune {

absl::StatusOr<ResidualSeries> RecordResidual(const RunConfig& config, int detector, const Recording& recording,
                                              const std::string& source_name) {
  if (detector < 0 || detector >= static_cast<int>(config.detectors.size())) {
    return absl::InvalidArgumentError(absl::StrCat("detector: no detectors[", detector, "]"));
  }
  RunConfig alone = config;
  alone.detectors = {config.detectors[detector]};
  alone.arming.clear();
  for (const ArmingCommand& command : config.arming) {
    if (command.detector.empty() || command.detector == config.detectors[detector].name) {
      alone.arming.push_back(command);
    }
  }
  std::vector<int> columns;
  for (size_t c = 0; c < config.channels.size(); ++c) {
    const int column = recording.ChannelIndex(config.channels[c].name);
    if (column < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(source_name, ": no column '", config.channels[c].name, "' for channels[", c, "]"));
    }
    columns.push_back(column);
  }
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(std::move(alone));
  if (!monitor.ok()) {
    // The lone detector is detectors[0] of the copy: name the original index.
    std::string message(monitor.status().message());
    if (message.rfind("detectors[0]", 0) == 0) message = absl::StrCat("detectors[", detector, "]", message.substr(12));
    return absl::Status(monitor.status().code(), message);
  }
  const int64_t n = recording.size();
  ResidualSeries series;
  series.t_ns = recording.time_ns;
  series.residual.resize(n);
  series.use.resize(n);
  series.armed.resize(n);
  std::vector<double> raw(columns.size());
  DetectorOutput output;
  std::vector<AlarmEvent> events;
  for (int64_t i = 0; i < n; ++i) {
    for (size_t c = 0; c < columns.size(); ++c) raw[c] = recording.columns[columns[c]][i];
    monitor->Step(recording.time_ns[i], raw, std::span<DetectorOutput>(&output, 1), &events);
    events.clear();
    // Step applies the arming due at this sample before stepping: armed() is this sample's state.
    // A detector settling after arming (arming_settle_samples) decides as a disarmed one: delta
    // steps, the sums are held at 0, no flag. So the replay sees those samples as disarmed.
    series.armed[i] = monitor->detector(0).armed() && !monitor->detector(0).settling() ? 1 : 0;
    if (output.state == DetectorState::kInputInvalid) {
      series.use[i] = SampleUse::kHeld;
      series.residual[i] = DetectorOutput::kNaN;
    } else if (std::isnan(output.residual)) {
      // Generators set a residual exactly when it is available (residual_generator.h).
      series.use[i] = SampleUse::kUnavailable;
      series.residual[i] = DetectorOutput::kNaN;
    } else {
      series.use[i] = SampleUse::kAvailable;
      series.residual[i] = output.residual;
    }
  }
  return series;
}

}  // namespace hotfire::tune
