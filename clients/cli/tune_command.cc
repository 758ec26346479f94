// hotfire tune: choose the CUSUM detectors' settings of a base configuration from fault-free
// recordings, for a target rate of false alarms per hour of armed time (docs/tuning.md).
//
//   hotfire tune --config BASE.json --recording FAULT_FREE.csv [--recording MORE.csv ...]
//       --target_false_alarms_per_hour F --out TUNED.json [--report REPORT.md]
//
// Writes TUNED.json (the base with the chosen values, loadable by `hotfire detect`), and with
// --report the Markdown report and REPORT.json beside it (same name, .json); --format json prints
// that JSON report on stdout too. Exit codes: 0 tuned; 1 an error, or a detector the data cannot
// support (the report is still written, TUNED.json is not); 2 a usage error.
//
// --recording may be repeated, and each value may also be a comma-separated list.
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "command_line.h"
#include "commands.h"
#include "recording_input.h"
#include "hotfire/formats/auto_fields.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/formats/text_file.h"
#include "hotfire/tune/tune_report.h"
#include "hotfire/tune/tuned_config.h"
#include "hotfire/tune/tuner.h"

namespace hotfire::cli {
namespace {

struct TuneFlags {
  std::string config, out, report, design_step, design_ramp_per_s, keep, timezone;
  std::vector<std::string> recordings;
  double target_false_alarms_per_hour = 0.0;
  int bootstrap_replicates = 30;
  int threads = 2;
  uint64_t seed = 1;
  bool quiet = false;
  OutputFormat format = OutputFormat::kText;
};

void AddFlags(CLI::App& app, TuneFlags* f) {
  AddTimezoneFlag(app, &f->timezone);
  app.add_option("--config", f->config, "the base run configuration (JSON; tuning values may be \"auto\")");
  app.add_option("--recording", f->recordings,
                 "fault-free CSV recording; repeat the flag (or separate paths with commas) for several")
      ->delimiter(',')
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  app.add_option("--target_false_alarms_per_hour", f->target_false_alarms_per_hour,
                 "the false alarms per hour of armed time each CUSUM detector may raise on fault-free data (> 0)");
  app.add_option("--out", f->out, "path of the tuned configuration (JSON)");
  app.add_option("--report", f->report, "path of the Markdown report (REPORT.json is written beside it)");
  app.add_option("--design_step", f->design_step,
                 "design step in the residual's SI unit: VALUE for every detector, or NAME=VALUE,... (default: 2 "
                 "residual std)");
  app.add_option("--design_ramp_per_s", f->design_ramp_per_s,
                 "design ramp in the residual's SI unit per s: VALUE or NAME=VALUE,... (default: 2 residual std per s)");
  app.add_option("--keep", f->keep,
                 "fields kept as the base gives them, comma-separated: t_det, lambda, theta, alpha, floor, method, "
                 "forgetting_factor, reference; NAME:FIELD for one detector");
  app.add_option("--bootstrap_replicates", f->bootstrap_replicates, "moving-block bootstrap resamples per detector");
  app.add_option("--threads", f->threads, "worker threads");
  app.add_option("--seed", f->seed, "random seed of the bootstrap")->check(NonNegative());
  app.add_flag("--quiet", f->quiet, "print nothing on stderr but errors and refusals");
  AddFormatFlag(app, &f->format);
}

// Every --recording value, each split on ',' (CLI11 splits; empty pieces dropped here).
std::vector<std::string> RecordingPaths(const TuneFlags& f) {
  std::vector<std::string> paths;
  for (const std::string& p : f.recordings) {
    if (!p.empty()) paths.push_back(p);
  }
  return paths;
}

// "VALUE" or "NAME=VALUE,...": sizes by detector name ("" for all).
absl::StatusOr<std::map<std::string, double>> ParseSizes(const std::string& text, const char* flag) {
  std::map<std::string, double> sizes;
  for (absl::string_view entry : absl::StrSplit(text, ',', absl::SkipEmpty())) {
    std::pair<std::string, std::string> kv = absl::StrSplit(entry, absl::MaxSplits('=', 1));
    std::string name, value;
    if (absl::StrContains(entry, '=')) {
      name = kv.first;
      value = kv.second;
    } else {
      value = std::string(entry);
    }
    double size = 0.0;
    if (!absl::SimpleAtod(value, &size)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--", flag, ": '", std::string(entry), "' is not VALUE or NAME=VALUE"));
    }
    sizes[name] = size;
  }
  return sizes;
}

// With "auto" values in the base, every tunable field that is not "auto" is kept as given:
// `--keep` entries "name:field" for every detector's fields but its autos.
void AddKeptBesideAutos(const formats::StrippedConfig& stripped, const RunConfig& base, tune::TuneOptions* options) {
  if (stripped.autos.empty()) return;
  std::map<std::string, std::set<std::string>> autos;  // detector name -> its auto fields
  for (const formats::AutoField& a : stripped.autos) autos[a.detector_name].insert(a.field);
  for (const DetectorConfig& detector : base.detectors) {
    const std::set<std::string>& chosen = autos[detector.name];
    for (const char* field : tune::kTunableFields) {
      if (!chosen.contains(field)) options->keep.insert(detector.name + ":" + field);
    }
  }
}

std::string JsonPathBeside(const std::string& report) {
  const size_t dot = report.rfind('.');
  const size_t slash = report.rfind('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return report + ".json";
  return report.substr(0, dot) + ".json";
}

}  // namespace

int TuneCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp(
      "hotfire tune",
      "Chooses the CUSUM detectors' settings of a base configuration from fault-free recordings for a target rate "
      "of false alarms per hour of armed time: writes the tuned configuration and a report (docs/tuning.md).");
  TuneFlags flags;
  AddFlags(*app, &flags);
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  const std::vector<std::string> recordings = RecordingPaths(flags);
  if (std::optional<int> missing = RequireFlags(*app, {"--config", "--recording", "--target_false_alarms_per_hour",
                                                       "--out"})) {
    return *missing;
  }
  if (recordings.empty()) return UsageError(*app, "--recording: no path given");
  if (!(flags.target_false_alarms_per_hour > 0)) {
    return UsageError(*app, absl::StrCat("--target_false_alarms_per_hour: must be > 0, got ",
                                         flags.target_false_alarms_per_hour));
  }
  const std::string& config_path = flags.config;
  const std::string& out = flags.out;
  const std::string& report = flags.report;
  const bool quiet = flags.quiet;
  tune::TuneOptions options;
  options.target_false_alarms_per_hour = flags.target_false_alarms_per_hour;
  options.bootstrap_replicates = flags.bootstrap_replicates;
  options.threads = flags.threads;
  options.seed = flags.seed;
  for (absl::string_view k : absl::StrSplit(flags.keep, ',', absl::SkipEmpty())) {
    options.keep.insert(std::string(k));
  }
  absl::StatusOr<std::map<std::string, double>> steps = ParseSizes(flags.design_step, "design_step");
  absl::StatusOr<std::map<std::string, double>> ramps = ParseSizes(flags.design_ramp_per_s, "design_ramp_per_s");
  if (!steps.ok() || !ramps.ok()) return UsageError(*app, (steps.ok() ? ramps.status() : steps.status()).message());
  options.design_step = *steps;
  options.design_ramp_per_s = *ramps;

  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<std::string> base_json = formats::ReadTextFile(config_path);
  if (!base_json.ok()) {
    std::fprintf(stderr, "hotfire tune: %s\n", std::string(base_json.status().message()).c_str());
    return 1;
  }
  // Values written "auto" are the ones to choose; with any of them, every other tunable field is
  // kept as given (without any, every tunable field is free, as before "auto" existed).
  absl::StatusOr<formats::StrippedConfig> stripped = formats::StripAutoFields(*base_json, config_path);
  if (!stripped.ok()) {
    std::fprintf(stderr, "hotfire tune: %s\n", std::string(stripped.status().message()).c_str());
    return 1;
  }
  *base_json = stripped->json;
  absl::StatusOr<RunConfig> base = formats::ParseRunConfigJson(*base_json, config_path);
  if (!base.ok()) {
    std::fprintf(stderr, "hotfire tune: %s\n", std::string(base.status().message()).c_str());
    return 1;
  }
  AddKeptBesideAutos(*stripped, *base, &options);
  std::vector<Recording> data;
  for (const std::string& path : recordings) {
    if (!quiet) std::fprintf(stderr, "reading %s\n", path.c_str());
    absl::StatusOr<Recording> r = ReadWholeRecordingFile(path, flags.timezone);
    if (!r.ok()) {
      std::fprintf(stderr, "hotfire tune: %s\n", std::string(r.status().message()).c_str());
      return 1;
    }
    data.push_back(*std::move(r));
  }
  const auto read = std::chrono::steady_clock::now();
  absl::StatusOr<tune::TuneResult> result = tune::Tune(*base, data, recordings, options);
  if (!result.ok()) {
    std::fprintf(stderr, "hotfire tune: %s\n", std::string(result.status().message()).c_str());
    return result.status().code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
  }
  const auto tuned = std::chrono::steady_clock::now();
  tune::ReportInputs inputs{config_path, recordings, std::chrono::duration<double>(tuned - start).count()};
  // One JSON text for stdout and REPORT.json, so that the two are the same bytes.
  const std::string report_json = tune::ReportJson(*result, inputs);
  if (flags.format == OutputFormat::kJson) std::fputs(report_json.c_str(), stdout);
  if (!report.empty()) {
    for (const auto& [path, text] : {std::pair{report, tune::ReportMarkdown(*result, inputs)},
                                     std::pair{JsonPathBeside(report), report_json}}) {
      if (absl::Status s = formats::WriteTextFileAtomically(path, text); !s.ok()) {
        std::fprintf(stderr, "hotfire tune: %s\n", std::string(s.message()).c_str());
        return 1;
      }
    }
  }
  for (const tune::DetectorTuning& t : result->detectors) {
    if (!t.refusal.empty()) {
      std::fprintf(stderr, "hotfire tune: refused: %s\n", t.refusal.c_str());
    } else if (!t.skip_reason.empty()) {
      if (!quiet) std::fprintf(stderr, "%-16s skipped: %s\n", t.name.c_str(), t.skip_reason.c_str());
    } else if (!quiet) {
      std::fprintf(stderr,
                   "%-16s t_det %g theta %lld alpha %g lambda %.4g floor %.4g: %.3g false alarms/h promised "
                   "(empirical %.3g, bootstrap %.3g-%.3g); step %.4g flagged in %.3g s\n",
                   t.name.c_str(), t.delta.t_det, static_cast<long long>(t.delta.theta_samples), t.delta.alpha,
                   t.cusum.lambda, t.delta.floor, t.promised_rate_per_hour, t.empirical_rate_per_hour, t.bootstrap_low,
                   t.bootstrap_high, t.design_step, t.mean_step_delay_s);
    }
  }
  if (result->AnyRefused()) {
    std::fprintf(stderr, "hotfire tune: %s not written: the data cannot support the target for every detector\n",
                 out.c_str());
    return 1;
  }
  absl::StatusOr<std::string> json = tune::TunedConfigJson(*base_json, config_path, *result);
  if (!json.ok()) {
    std::fprintf(stderr, "hotfire tune: %s\n", std::string(json.status().message()).c_str());
    return 1;
  }
  if (absl::Status s = formats::WriteTextFileAtomically(out, *json); !s.ok()) {
    std::fprintf(stderr, "hotfire tune: %s\n", std::string(s.message()).c_str());
    return 1;
  }
  if (!quiet) {
    std::fprintf(stderr, "wrote %s (read %.1f s, tuned %.1f s)\n", out.c_str(),
                 std::chrono::duration<double>(read - start).count(),
                 std::chrono::duration<double>(tuned - read).count());
  }
  return 0;
}

}  // namespace hotfire::cli
