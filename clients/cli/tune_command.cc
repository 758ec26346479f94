// hotfire tune: choose the CUSUM detectors' settings of a base configuration from fault-free
// recordings, for a target rate of false alarms per hour of armed time (docs/tuning.md).
//
//   hotfire tune --config BASE.json --recording FAULT_FREE.csv [--recording MORE.csv ...]
//       --target_false_alarms_per_hour F --out TUNED.json [--report REPORT.md]
//
// Writes TUNED.json (the base with the chosen values, loadable by `hotfire detect`), and with
// --report the Markdown report and REPORT.json beside it (same name, .json). Exit codes: 0 tuned;
// 1 an error, or a detector the data cannot support (the report is still written, TUNED.json is
// not); 2 a usage error.
//
// --recording is the flag every command shares (cli_flags.h), a single string in Abseil: a
// repeated flag keeps only its last value. So tune reads every --recording occurrence from the
// process's command line (/proc/self/cmdline), and each value may also be a comma-separated list.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "cli_flags.h"
#include "commands.h"
#include "hotfire/formats/auto_fields.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/formats/text_file.h"
#include "hotfire/tune/tune_report.h"
#include "hotfire/tune/tuned_config.h"
#include "hotfire/tune/tuner.h"

ABSL_FLAG(double, target_false_alarms_per_hour, 0.0,
          "tune: the false alarms per hour of armed time each CUSUM detector may raise on fault-free data (> 0)");
ABSL_FLAG(std::string, out, "", "tune: path of the tuned configuration (JSON)");
ABSL_FLAG(std::string, report, "", "tune: path of the Markdown report (REPORT.json is written beside it)");
ABSL_FLAG(std::string, design_step, "",
          "tune: design step in the residual's SI unit: VALUE for every detector, or NAME=VALUE,... (default: 2 "
          "residual std)");
ABSL_FLAG(std::string, design_ramp_per_s, "",
          "tune: design ramp in the residual's SI unit per s: VALUE or NAME=VALUE,... (default: 2 residual std per s)");
ABSL_FLAG(std::string, keep, "",
          "tune: fields kept as the base gives them, comma-separated: t_det, lambda, theta, alpha, floor, method, "
          "forgetting_factor, reference; NAME:FIELD for one detector");
ABSL_FLAG(int, tune_bootstrap_replicates, 30, "tune: moving-block bootstrap resamples per detector");
ABSL_FLAG(int, tune_threads, 2, "tune: worker threads");

namespace hotfire::cli {
namespace {

// Every value of --recording on the command line (repeated flags accumulate), each split on ','.
std::vector<std::string> RecordingPaths() {
  std::vector<std::string> values;
  std::ifstream cmdline("/proc/self/cmdline", std::ios::binary);
  std::vector<std::string> argv;
  for (std::string arg; std::getline(cmdline, arg, '\0');) argv.push_back(arg);
  for (size_t i = 0; i < argv.size(); ++i) {
    for (const char* prefix : {"--recording", "-recording"}) {
      if (argv[i] == prefix && i + 1 < argv.size()) {
        values.push_back(argv[++i]);
      } else if (absl::StartsWith(argv[i], std::string(prefix) + "=")) {
        values.push_back(argv[i].substr(std::string(prefix).size() + 1));
      }
    }
  }
  if (values.empty() && !absl::GetFlag(FLAGS_recording).empty()) values.push_back(absl::GetFlag(FLAGS_recording));
  std::vector<std::string> paths;
  for (const std::string& v : values) {
    for (absl::string_view p : absl::StrSplit(v, ',', absl::SkipEmpty())) paths.emplace_back(p);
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
  if (!args.empty()) {
    std::fprintf(stderr, "hotfire tune: unexpected argument '%s'\n", args[0].c_str());
    return 2;
  }
  const std::string config_path = absl::GetFlag(FLAGS_config);
  const std::string out = absl::GetFlag(FLAGS_out);
  const std::string report = absl::GetFlag(FLAGS_report);
  const std::vector<std::string> recordings = RecordingPaths();
  const bool quiet = absl::GetFlag(FLAGS_quiet);
  if (config_path.empty() || recordings.empty() || out.empty() ||
      absl::GetFlag(FLAGS_target_false_alarms_per_hour) <= 0) {
    std::fprintf(stderr,
                 "hotfire tune: --config, --recording (one or more), --target_false_alarms_per_hour (> 0) and --out "
                 "are required\n");
    return 2;
  }
  tune::TuneOptions options;
  options.target_false_alarms_per_hour = absl::GetFlag(FLAGS_target_false_alarms_per_hour);
  options.bootstrap_replicates = absl::GetFlag(FLAGS_tune_bootstrap_replicates);
  options.threads = absl::GetFlag(FLAGS_tune_threads);
  options.seed = absl::GetFlag(FLAGS_seed);
  for (absl::string_view k : absl::StrSplit(absl::GetFlag(FLAGS_keep), ',', absl::SkipEmpty())) {
    options.keep.insert(std::string(k));
  }
  absl::StatusOr<std::map<std::string, double>> steps = ParseSizes(absl::GetFlag(FLAGS_design_step), "design_step");
  absl::StatusOr<std::map<std::string, double>> ramps =
      ParseSizes(absl::GetFlag(FLAGS_design_ramp_per_s), "design_ramp_per_s");
  if (!steps.ok() || !ramps.ok()) {
    std::fprintf(stderr, "hotfire tune: %s\n",
                 std::string((steps.ok() ? ramps.status() : steps.status()).message()).c_str());
    return 2;
  }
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
    absl::StatusOr<Recording> r = formats::ReadRecordingCsv(path);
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
  if (!report.empty()) {
    for (const auto& [path, text] : {std::pair{report, tune::ReportMarkdown(*result, inputs)},
                                     std::pair{JsonPathBeside(report), tune::ReportJson(*result, inputs)}}) {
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
