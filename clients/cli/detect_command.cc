// hotfire detect: run a configuration's detectors over a CSV recording.
//
// Writes <out_dir>/outputs.csv (every sample's outputs for every detector, numbers in shortest
// round-trip form so two runs compare bit for bit) and <out_dir>/episodes.csv (the alarm
// episodes), then prints a summary per detector. Nothing partial is written on an error.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "command_line.h"
#include "commands.h"
#include "hotfire/formats/episodes_csv.h"
#include "hotfire/formats/outputs_csv.h"
#include "hotfire/formats/plausibility.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/formats/json_writer.h"
#include "hotfire/run_monitor.h"

namespace hotfire::cli {
namespace {

struct DetectResult {
  std::vector<std::string> detector_names;
  std::vector<formats::AlarmEpisode> episodes;
  std::vector<int64_t> input_faults;  // per detector, all kinds together
  std::vector<int64_t> flagged_samples;
};

// Maps each configured channel to its column in the recording.
absl::StatusOr<std::vector<int>> MapChannels(const RunConfig& config, const Recording& recording,
                                             const std::string& recording_path, const std::string& config_path) {
  std::vector<int> columns;
  for (size_t c = 0; c < config.channels.size(); ++c) {
    const int column = recording.ChannelIndex(config.channels[c].name);
    if (column < 0) {
      std::string names;
      for (const std::string& n : recording.channel_names) absl::StrAppend(&names, names.empty() ? "" : ", ", n);
      return absl::InvalidArgumentError(absl::StrCat(recording_path, ":1: no column '", config.channels[c].name,
                                                     "' for channels[", c, "] of ", config_path,
                                                     " (columns: ", names, ")"));
    }
    columns.push_back(column);
  }
  return columns;
}

// `quiet`: nothing on stderr; `progress`: a percentage line redrawn with '\r' (a terminal only).
absl::StatusOr<DetectResult> Detect(const std::string& recording_path, const std::string& config_path,
                                    const std::string& outputs_path, bool quiet, bool progress) {
  absl::StatusOr<RunConfig> config = formats::ReadRunConfigJson(config_path);
  if (!config.ok()) return config.status();
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(*config);
  if (!monitor.ok()) return absl::InvalidArgumentError(absl::StrCat(config_path, ": ", monitor.status().message()));
  if (!quiet) std::fprintf(stderr, "reading %s\n", recording_path.c_str());
  absl::StatusOr<Recording> recording = formats::ReadRecordingCsv(recording_path);
  if (!recording.ok()) return recording.status();
  absl::StatusOr<std::vector<int>> columns = MapChannels(*config, *recording, recording_path, config_path);
  if (!columns.ok()) return columns.status();
  for (const std::string& line : formats::PlausibilityLines(formats::CheckPlausibility(*config, *recording))) {
    std::fprintf(stderr, "warning: %s: %s\n", recording_path.c_str(), line.c_str());  // advisory: the run goes on
  }

  formats::OutputColumnsSpec spec;
  for (int d = 0; d < monitor->detector_count(); ++d) {
    spec.detector_names.push_back(monitor->detector(d).name());
    spec.flag_names.emplace_back(monitor->detector(d).flag_names().s1, monitor->detector(d).flag_names().s2);
  }
  std::optional<formats::OutputsCsvWriter> writer;
  if (outputs_path != "none") {
    absl::StatusOr<formats::OutputsCsvWriter> opened = formats::OutputsCsvWriter::Open(outputs_path, spec);
    if (!opened.ok()) return opened.status();
    writer.emplace(*std::move(opened));
  }

  const int detectors = monitor->detector_count();
  std::vector<double> raw(columns->size());
  std::vector<DetectorOutput> outputs(detectors);
  std::vector<AlarmEvent> events;
  DetectResult result;
  result.flagged_samples.assign(detectors, 0);
  const int64_t n = recording->size();
  const auto start = std::chrono::steady_clock::now();
  int last_percent = -1;
  for (int64_t i = 0; i < n; ++i) {
    for (size_t c = 0; c < columns->size(); ++c) raw[c] = recording->columns[(*columns)[c]][i];
    monitor->Step(recording->time_ns[i], raw, outputs, &events);
    if (writer) writer->Append(recording->time_ns[i], outputs);
    for (int d = 0; d < detectors; ++d) result.flagged_samples[d] += outputs[d].flag_s1 || outputs[d].flag_s2;
    if (progress && (i & 0x3fff) == 0) {
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const int percent = static_cast<int>(100 * i / n);
      if (elapsed > 1.0 && percent != last_percent) {
        std::fprintf(stderr, "\rdetect: %3d%% (%lld of %lld samples)", percent, static_cast<long long>(i),
                     static_cast<long long>(n));
        last_percent = percent;
      }
    }
  }
  if (last_percent >= 0) std::fprintf(stderr, "\rdetect: 100%% (%lld samples)          \n", static_cast<long long>(n));
  monitor->Finish(&events);
  if (writer) {
    if (absl::Status s = writer->Commit(); !s.ok()) return s;
  }

  for (const AlarmEvent& e : events) {
    if (e.kind != AlarmEvent::Kind::kCleared) continue;
    const Detector& d = monitor->detector(e.detector);
    result.episodes.push_back({d.name(), e.direction,
                               e.direction == FlagDirection::kS1 ? d.flag_names().s1 : d.flag_names().s2,
                               e.start_ns, e.end_ns});
  }
  std::stable_sort(result.episodes.begin(), result.episodes.end(),
                   [](const formats::AlarmEpisode& a, const formats::AlarmEpisode& b) { return a.start_ns < b.start_ns; });
  for (int d = 0; d < detectors; ++d) {
    int64_t faults = 0;
    for (int k = 1; k < kInputFaultCount; ++k) faults += monitor->detector(d).input_fault_count(static_cast<InputFault>(k));
    result.input_faults.push_back(faults);
    result.detector_names.push_back(monitor->detector(d).name());
  }
  return result;
}

}  // namespace

int DetectCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp(
      "hotfire detect", "Runs a configuration's detectors over a CSV recording: writes the per-sample outputs and the "
                        "alarm episodes, prints a summary per detector.");
  std::string recording, config, out_dir, outputs, episodes;
  bool quiet = false;
  OutputFormat format = OutputFormat::kText;
  app->add_option("--recording", recording, "CSV recording: a time_ns column, then one column per channel");
  app->add_option("--config", config, "JSON run configuration (docs/configuration.md)");
  app->add_option("--out_dir", out_dir, "directory for outputs.csv and episodes.csv (created if missing)");
  app->add_option("--outputs", outputs,
                  "path of the per-sample outputs CSV (default <out_dir>/outputs.csv); 'none' writes no outputs, "
                  "only the episodes (for parameter sweeps)");
  app->add_option("--episodes", episodes, "path of the episodes CSV (default <out_dir>/episodes.csv)");
  app->add_flag("--quiet", quiet, "print nothing on stderr but errors");
  AddFormatFlag(*app, &format);
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  if (std::optional<int> missing = RequireFlags(*app, {"--recording", "--config"})) return *missing;
  if (out_dir.empty() && (outputs.empty() || episodes.empty())) {
    return UsageError(*app, "--out_dir (or both --outputs and --episodes) is required");
  }
  if (!out_dir.empty()) {
    std::error_code error;
    std::filesystem::create_directories(out_dir, error);
    if (error) {
      std::fprintf(stderr, "hotfire detect: cannot create --out_dir '%s': %s\n", out_dir.c_str(),
                   error.message().c_str());
      return 1;
    }
  }
  if (outputs.empty()) outputs = out_dir + "/outputs.csv";
  if (episodes.empty()) episodes = out_dir + "/episodes.csv";
  const bool progress = !quiet && ::isatty(STDERR_FILENO) == 1;
  absl::StatusOr<DetectResult> result = Detect(recording, config, outputs, quiet, progress);
  if (!result.ok()) {
    std::fprintf(stderr, "hotfire detect: %s\n", std::string(result.status().message()).c_str());
    return 1;
  }
  if (absl::Status s = formats::WriteEpisodesCsv(result->episodes, episodes); !s.ok()) {
    if (outputs != "none") std::remove(outputs.c_str());  // the two files go together
    std::fprintf(stderr, "hotfire detect: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  std::vector<int64_t> episode_counts;
  for (const std::string& name : result->detector_names) {
    episode_counts.push_back(std::count_if(result->episodes.begin(), result->episodes.end(),
                                           [&name](const formats::AlarmEpisode& e) { return e.detector == name; }));
  }
  if (format == OutputFormat::kJson) {
    std::string json = "{\"detectors\": [";
    for (size_t d = 0; d < result->detector_names.size(); ++d) {
      absl::StrAppend(&json, d == 0 ? "\n" : ",\n", "  {\"detector\": ", formats::JsonQuote(result->detector_names[d]),
                      ", \"episodes\": ", episode_counts[d], ", \"flagged_samples\": ", result->flagged_samples[d],
                      ", \"invalid_inputs\": ", result->input_faults[d], "}");
    }
    absl::StrAppend(&json, "\n], \"episodes\": ", result->episodes.size(), ", \"episodes_file\": ", formats::JsonQuote(episodes),
                    ", \"outputs_file\": ", outputs == "none" ? "null" : formats::JsonQuote(outputs), "}\n");
    std::fputs(json.c_str(), stdout);
    return 0;
  }
  std::printf("%-28s %9s %16s %15s\n", "detector", "episodes", "flagged_samples", "invalid_inputs");
  for (size_t d = 0; d < result->detector_names.size(); ++d) {
    std::printf("%-28s %9lld %16lld %15lld\n", result->detector_names[d].c_str(),
                static_cast<long long>(episode_counts[d]), static_cast<long long>(result->flagged_samples[d]),
                static_cast<long long>(result->input_faults[d]));
  }
  if (outputs == "none") {
    std::printf("wrote %s (%zu episodes; no per-sample outputs)\n", episodes.c_str(), result->episodes.size());
  } else {
    std::printf("wrote %s and %s (%zu episodes)\n", outputs.c_str(), episodes.c_str(), result->episodes.size());
  }
  return 0;
}

}  // namespace hotfire::cli
