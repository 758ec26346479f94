// hotfire detect: run a configuration's detectors over a recording (CSV, or HDF5 where built in),
// streamed block by block through OpenRecording, so memory does not grow with the file.
//
// Writes <out_dir>/outputs.csv (every sample's outputs for every detector, numbers in shortest
// round-trip form so two runs compare bit for bit) and <out_dir>/episodes.csv (the alarm
// episodes), then prints a summary per detector. Nothing partial is written on an error, and a
// failed run removes the outputs an earlier run left at those paths (saying so), so that what is
// there is always the last successful run's of these very flags.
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
#include "hotfire/formats/recording_reader.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/formats/json_writer.h"
#include "hotfire/config_windows.h"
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
absl::StatusOr<std::vector<int>> MapChannels(const RunConfig& config, const std::vector<std::string>& channel_names,
                                             const std::string& recording_path, const std::string& config_path) {
  std::vector<int> columns;
  for (size_t c = 0; c < config.channels.size(); ++c) {
    const auto found = std::find(channel_names.begin(), channel_names.end(), config.channels[c].name);
    if (found == channel_names.end()) {
      // At most 20 names, each cut short: the header comes from the file.
      std::string names;
      for (size_t i = 0; i < channel_names.size() && i < 20; ++i) {
        absl::StrAppend(&names, i == 0 ? "" : ", ", formats::QuoteForError(channel_names[i]));
      }
      if (channel_names.size() > 20) absl::StrAppend(&names, ", and ", channel_names.size() - 20, " more");
      return absl::InvalidArgumentError(absl::StrCat(recording_path, ":1: no column '", config.channels[c].name,
                                                     "' for channels[", c, "] of ", config_path,
                                                     " (columns: ", names, ")"));
    }
    columns.push_back(static_cast<int>(found - channel_names.begin()));
  }
  return columns;
}

struct DetectOptions {
  std::string recording_path;
  std::string config_path;
  std::string outputs_path;  // "none": no per-sample outputs
  formats::RecordingOptions recording;
  int64_t max_window_bytes = 0;
  bool quiet = false;
  bool progress = false;  // a line redrawn with '\r' (a terminal only)
};

void PrintWarnings(formats::RecordingReader& reader) {
  for (const std::string& line : reader.TakeWarnings()) std::fprintf(stderr, "warning: %s\n", line.c_str());
}

// Streams the recording through the detectors block by block: memory is one block, the
// detectors' windows (bounded by --max_window_memory_mb) and the episodes, whatever the file's
// length.
absl::StatusOr<DetectResult> Detect(const DetectOptions& options) {
  const std::string& config_path = options.config_path;
  absl::StatusOr<RunConfig> config = formats::ReadRunConfigJson(config_path);
  if (!config.ok()) return config.status();
  // Before RunMonitor::Create, which allocates the windows.
  if (absl::Status s = CheckWindowMemory(*config, options.max_window_bytes, "--max_window_memory_mb"); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(config_path, ": ", s.message()));
  }
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(*config);
  if (!monitor.ok()) return absl::InvalidArgumentError(absl::StrCat(config_path, ": ", monitor.status().message()));
  if (!options.quiet) std::fprintf(stderr, "reading %s\n", options.recording_path.c_str());
  absl::StatusOr<std::unique_ptr<formats::RecordingReader>> reader =
      formats::OpenRecording(options.recording_path, options.recording);
  if (!reader.ok()) return reader.status();
  absl::StatusOr<std::vector<int>> columns =
      MapChannels(*config, (*reader)->channel_names(), options.recording_path, config_path);
  if (!columns.ok()) return columns.status();
  formats::PlausibilityAccumulator plausibility(*config, (*reader)->channel_names());

  formats::OutputColumnsSpec spec;
  for (int d = 0; d < monitor->detector_count(); ++d) {
    spec.detector_names.push_back(monitor->detector(d).name());
    spec.flag_names.emplace_back(monitor->detector(d).flag_names().s1, monitor->detector(d).flag_names().s2);
  }
  std::optional<formats::OutputsCsvWriter> writer;
  if (options.outputs_path != "none") {
    absl::StatusOr<formats::OutputsCsvWriter> opened = formats::OutputsCsvWriter::Open(options.outputs_path, spec);
    if (!opened.ok()) return opened.status();
    writer.emplace(*std::move(opened));
  }

  constexpr int64_t kBlockRows = 4096;
  const int detectors = monitor->detector_count();
  std::vector<double> raw(columns->size());
  std::vector<DetectorOutput> outputs(detectors);
  std::vector<AlarmEvent> events;
  DetectResult result;
  result.flagged_samples.assign(detectors, 0);
  formats::SampleBlock block;
  int64_t n = 0;
  const auto start = std::chrono::steady_clock::now();
  auto last_progress = start;
  bool progress_shown = false;
  while (true) {
    absl::StatusOr<int64_t> rows = (*reader)->Read(kBlockRows, &block);
    PrintWarnings(**reader);  // as soon as they are known, before a possible error
    if (!rows.ok()) {
      if (progress_shown) std::fputc('\n', stderr);
      return rows.status();
    }
    if (*rows == 0) break;
    plausibility.Add(block.columns);
    for (int64_t i = 0; i < *rows; ++i) {
      for (size_t c = 0; c < columns->size(); ++c) raw[c] = block.columns[(*columns)[c]][i];
      monitor->Step(block.time_ns[i], raw, outputs, &events);
      if (writer) writer->Append(block.time_ns[i], outputs);
      for (int d = 0; d < detectors; ++d) result.flagged_samples[d] += outputs[d].flag_s1 || outputs[d].flag_s2;
    }
    n += *rows;
    if (options.progress) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last_progress > std::chrono::seconds(1)) {
        std::fprintf(stderr, "\rdetect: %lld samples", static_cast<long long>(n));
        last_progress = now;
        progress_shown = true;
      }
    }
  }
  if (progress_shown) std::fprintf(stderr, "\rdetect: %lld samples, done\n", static_cast<long long>(n));
  monitor->Finish(&events);
  if (writer) {
    if (absl::Status s = writer->Commit(); !s.ok()) return s;
  }
  // Advisory, after the run (the medians need all of it): the run goes on.
  for (const std::string& line : formats::PlausibilityLines(plausibility.Report())) {
    std::fprintf(stderr, "warning: %s: %s\n", options.recording_path.c_str(), line.c_str());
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

// After a failed run: outputs of an earlier run at the paths this run would have written are
// removed (and named on stderr), so that nobody takes them for this run's results.
void RemoveStaleOutputs(const std::vector<std::string>& paths) {
  for (const std::string& path : paths) {
    std::error_code error;
    if (path == "none" || !std::filesystem::is_regular_file(path, error)) continue;
    if (std::filesystem::remove(path, error)) {
      std::fprintf(stderr, "hotfire detect: removed %s of an earlier run, so that it is not taken for this run's\n",
                   path.c_str());
    } else {
      std::fprintf(stderr, "hotfire detect: warning: %s is from an earlier run, not this one, and could not be removed: %s\n",
                   path.c_str(), error.message().c_str());
    }
  }
}

}  // namespace

int DetectCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp(
      "hotfire detect", "Runs a configuration's detectors over a recording, streamed: writes the per-sample outputs and the "
                        "alarm episodes, prints a summary per detector.");
  std::string recording, config, out_dir, outputs, episodes, timezone;
  int64_t max_window_memory_mb = kDefaultMaxWindowBytes >> 20;
  bool quiet = false;
  OutputFormat format = OutputFormat::kText;
  app->add_option("--recording", recording,
                  "recording: CSV (a time_ns, time_s or datetime column, then one column per channel; docs/recordings.md)");
  app->add_option("--config", config, "JSON run configuration (docs/configuration.md)");
  app->add_option("--out_dir", out_dir, "directory for outputs.csv and episodes.csv (created if missing)");
  app->add_option("--outputs", outputs,
                  "path of the per-sample outputs CSV (default <out_dir>/outputs.csv); 'none' writes no outputs, "
                  "only the episodes (for parameter sweeps)");
  app->add_option("--episodes", episodes, "path of the episodes CSV (default <out_dir>/episodes.csv)");
  app->add_option("--timezone", timezone,
                  "IANA time zone (Europe/Paris) of datetime values without a UTC offset; default: read them as UTC, "
                  "with a warning");
  app->add_option("--max_window_memory_mb", max_window_memory_mb,
                  "refuse a configuration whose detector windows would hold more than this, MiB (8 bytes a window "
                  "sample)")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 40));
  app->add_flag("--quiet", quiet, "print nothing on stderr but errors");
  AddFormatFlag(*app, &format);
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  if (std::optional<int> missing = RequireFlags(*app, {"--recording", "--config"})) return *missing;
  if (out_dir.empty() && (outputs.empty() || episodes.empty())) {
    return UsageError(*app, "--out_dir (or both --outputs and --episodes) is required");
  }
  if (!out_dir.empty()) {
    if (absl::Status created = CreateOutputDirectory(out_dir); !created.ok()) {
      std::fprintf(stderr, "hotfire detect: %s\n", std::string(created.message()).c_str());
      return 1;
    }
  }
  if (outputs.empty()) outputs = out_dir + "/outputs.csv";
  if (episodes.empty()) episodes = out_dir + "/episodes.csv";
  DetectOptions options;
  options.recording_path = recording;
  options.config_path = config;
  options.outputs_path = outputs;
  options.recording.timezone = timezone;
  options.max_window_bytes = max_window_memory_mb << 20;
  options.quiet = quiet;
  options.progress = !quiet && ::isatty(STDERR_FILENO) == 1;
  absl::StatusOr<DetectResult> result = Detect(options);
  if (!result.ok()) {
    std::fprintf(stderr, "hotfire detect: %s\n", std::string(result.status().message()).c_str());
    RemoveStaleOutputs({outputs, episodes});
    return 1;
  }
  if (absl::Status s = formats::WriteEpisodesCsv(result->episodes, episodes); !s.ok()) {
    std::fprintf(stderr, "hotfire detect: %s\n", std::string(s.message()).c_str());
    RemoveStaleOutputs({outputs, episodes});  // the two files go together
    return 1;
  }
  if (outputs == "none" && !out_dir.empty()) {
    // Episodes alone: an outputs.csv beside them would be an earlier run's.
    RemoveStaleOutputs({out_dir + "/outputs.csv"});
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
