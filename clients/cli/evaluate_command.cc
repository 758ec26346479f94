// `hotfire evaluate`: scores the alarm episodes of each detector against a run's labels.
//
//   hotfire evaluate --episodes=episodes.csv --labels=labels.csv --recording=run.csv
//       [--eval_scored_from_s=S] [--eval_skip_samples=N] [--eval_grace_s=1]
//       [--eval_nab_window_s=60] [--eval_nab_function=skab|nab_sigmoid]
//       [--eval_detector=a,b] [--eval_format=text|csv|json]
//
// The recording gives the time axis (point-wise scoring and scored time); its channels are not
// read. Definitions of every number are in docs/evaluation.md and hotfire/eval/episode_scorer.h.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <string>
#include <system_error>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "cli_flags.h"
#include "commands.h"
#include "hotfire/eval/episode.h"
#include "hotfire/eval/episode_scorer.h"
#include "hotfire/eval/nab_score.h"
#include "hotfire/formats/episodes_csv.h"
#include "hotfire/formats/labels_csv.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/labels.h"

ABSL_FLAG(double, eval_scored_from_s, -std::numeric_limits<double>::infinity(),
          "evaluate: samples, episodes and changepoints before this recording time (s) are not scored");
ABSL_FLAG(int64_t, eval_skip_samples, 0,
          "evaluate: the first N samples of the recording are not scored (SKAB: 400); combined with "
          "--eval_scored_from_s, the later of the two applies");
ABSL_FLAG(double, eval_grace_s, 1.0,
          "evaluate: an episode starting up to this long after a fault's end still detects it (s)");
ABSL_FLAG(double, eval_nab_window_s, 60.0, "evaluate: NAB window to the right of each changepoint (s)");
ABSL_FLAG(std::string, eval_nab_function, "skab",
          "evaluate: NAB true-positive curve: skab (SKAB/tsad) or nab_sigmoid (Lavin & Ahmad 2015)");
ABSL_FLAG(std::string, eval_detector, "",
          "evaluate: comma-separated detector names to score (default: every detector of --config, or else "
          "every detector in --episodes); "
          "a named detector without episodes is scored as silent");
ABSL_FLAG(std::string, eval_format, "text", "evaluate: output format: text, csv or json");

namespace hotfire::cli {
namespace {

struct DetectorScore {
  std::string detector;
  eval::RunScore score;
};

// Seconds from a flag as int64 nanoseconds; +-inf saturate (an unbounded scored_from).
absl::StatusOr<int64_t> SecondsToNs(double seconds, const char* flag) {
  if (std::isnan(seconds)) return absl::InvalidArgumentError(absl::StrCat("--", flag, ": must be a number, got nan"));
  constexpr double kLimit = 9.2e9;  // |seconds| beyond this does not fit int64 nanoseconds
  if (seconds <= -kLimit) return std::numeric_limits<int64_t>::min();
  if (seconds >= kLimit) return std::numeric_limits<int64_t>::max();
  return static_cast<int64_t>(std::llround(seconds * 1e9));
}

// Shortest text that reads back as the same double; `nan_text` for NaN.
std::string Number(double value, const char* nan_text) {
  if (std::isnan(value)) return nan_text;
  char buffer[64];
  const std::to_chars_result r = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return r.ec == std::errc() ? std::string(buffer, r.ptr) : absl::StrFormat("%.17g", value);
}

std::string Seconds(int64_t ns) { return Number(static_cast<double>(ns) / eval::kNanosPerSecond, "nan"); }

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          out += absl::StrFormat("\\u%04x", static_cast<int>(c));
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string Fixed(double value, int decimals) {
  return std::isnan(value) ? std::string("n/a") : absl::StrFormat("%.*f", decimals, value);
}

void PrintText(const std::vector<DetectorScore>& scores, const eval::ScoringOptions& options) {
  for (const DetectorScore& d : scores) {
    const eval::RunScore& r = d.score;
    std::printf("detector %s\n", d.detector.c_str());
    std::printf("  faults: %lld of %zu detected (mean delay %s s)", static_cast<long long>(r.FaultsDetected()),
                r.faults.size(), Fixed(r.MeanDelaySeconds(), 3).c_str());
    if (r.faults_not_scored > 0) std::printf(", %lld before scored_from", static_cast<long long>(r.faults_not_scored));
    std::printf("\n");
    if (!r.faults.empty()) {
      std::printf("    %-20s %12s %12s %-9s %10s %7s\n", "fault", "start_s", "end_s", "detected", "delay_s",
                  "alarms");
      for (const eval::FaultResult& f : r.faults) {
        const std::string detected = !f.detected ? "no" : f.detected_by_open_episode ? "open" : "yes";
        std::printf("    %-20s %12.3f %12.3f %-9s %10s %7lld\n", f.name.empty() ? "-" : f.name.c_str(),
                    static_cast<double>(f.start_ns) / eval::kNanosPerSecond,
                    static_cast<double>(f.end_ns) / eval::kNanosPerSecond, detected.c_str(),
                    f.detected ? absl::StrFormat("%.3f", f.DelaySeconds()).c_str() : "-",
                    static_cast<long long>(f.alarms_in_window));
      }
    }
    std::printf("  false alarms: %lld (%s per hour over %s s fault-free); transient alarms: %lld; not scored: %lld\n",
                static_cast<long long>(r.false_alarms), Fixed(r.FalseAlarmsPerHour(), 3).c_str(),
                Fixed(static_cast<double>(r.fault_free_ns) / eval::kNanosPerSecond, 3).c_str(),
                static_cast<long long>(r.transient_alarms), static_cast<long long>(r.episodes_not_scored));
    const eval::PointwiseCounts& c = r.pointwise;
    std::printf("  point-wise: TP %lld  FP %lld  TN %lld  FN %lld  precision %s  recall %s  F1 %s  FAR %s %%  MAR %s %%\n",
                static_cast<long long>(c.true_positives), static_cast<long long>(c.false_positives),
                static_cast<long long>(c.true_negatives), static_cast<long long>(c.false_negatives),
                Fixed(c.Precision(), 3).c_str(), Fixed(c.Recall(), 3).c_str(), Fixed(c.F1(), 3).c_str(),
                Fixed(c.FalseAlarmRatePercent(), 2).c_str(), Fixed(c.MissedAlarmRatePercent(), 2).c_str());
    std::printf("  NAB (%s s windows, %lld changepoints, TP %lld FN %lld FP %lld):",
                Seconds(options.nab_window_ns).c_str(), static_cast<long long>(r.nab.windows),
                static_cast<long long>(r.nab.true_positives), static_cast<long long>(r.nab.false_negatives),
                static_cast<long long>(r.nab.false_positives));
    for (const eval::NabProfileScore& p : r.nab.profiles) {
      std::printf("  %s %s", p.profile.c_str(), Fixed(p.Normalized(), 2).c_str());
    }
    std::printf("\n");
  }
}

void PrintCsv(const std::vector<DetectorScore>& scores, const eval::ScoringOptions& options) {
  std::vector<std::string> header = {"detector",        "faults",          "faults_detected",
                                     "faults_not_scored", "mean_delay_s",  "false_alarms",
                                     "false_alarms_per_hour", "fault_free_s", "transient_alarms",
                                     "fault_window_alarms", "episodes_not_scored", "tp",
                                     "fp",              "tn",              "fn",
                                     "precision",       "recall",          "f1",
                                     "far_percent",     "mar_percent",     "nab_windows"};
  for (const eval::NabProfile& p : options.nab_profiles) header.push_back(absl::StrCat("nab_", p.name));
  std::printf("%s\n", absl::StrJoin(header, ",").c_str());
  for (const DetectorScore& d : scores) {
    const eval::RunScore& r = d.score;
    const eval::PointwiseCounts& c = r.pointwise;
    std::vector<std::string> row = {
        d.detector,
        absl::StrCat(r.faults.size()),
        absl::StrCat(r.FaultsDetected()),
        absl::StrCat(r.faults_not_scored),
        Number(r.MeanDelaySeconds(), "nan"),
        absl::StrCat(r.false_alarms),
        Number(r.FalseAlarmsPerHour(), "nan"),
        Seconds(r.fault_free_ns),
        absl::StrCat(r.transient_alarms),
        absl::StrCat(r.fault_window_alarms),
        absl::StrCat(r.episodes_not_scored),
        absl::StrCat(c.true_positives),
        absl::StrCat(c.false_positives),
        absl::StrCat(c.true_negatives),
        absl::StrCat(c.false_negatives),
        Number(c.Precision(), "nan"),
        Number(c.Recall(), "nan"),
        Number(c.F1(), "nan"),
        Number(c.FalseAlarmRatePercent(), "nan"),
        Number(c.MissedAlarmRatePercent(), "nan"),
        absl::StrCat(r.nab.windows)};
    for (const eval::NabProfileScore& p : r.nab.profiles) row.push_back(Number(p.Normalized(), "nan"));
    std::printf("%s\n", absl::StrJoin(row, ",").c_str());
  }
}

void PrintJson(const std::vector<DetectorScore>& scores, const eval::ScoringOptions& options) {
  auto num = [](double v) { return Number(v, "null"); };
  std::string out = absl::StrCat("{\"options\":{\"scored_from_s\":",
                                 options.scored_from_ns == std::numeric_limits<int64_t>::min()
                                     ? std::string("null")
                                     : Seconds(options.scored_from_ns),
                                 ",\"grace_s\":", Seconds(options.detection_grace_ns),
                                 ",\"nab_window_s\":", Seconds(options.nab_window_ns), "},\"detectors\":[");
  for (size_t i = 0; i < scores.size(); ++i) {
    const eval::RunScore& r = scores[i].score;
    const eval::PointwiseCounts& c = r.pointwise;
    if (i > 0) out += ",";
    absl::StrAppend(&out, "{\"detector\":", JsonString(scores[i].detector), ",\"faults\":[");
    for (size_t k = 0; k < r.faults.size(); ++k) {
      const eval::FaultResult& f = r.faults[k];
      if (k > 0) out += ",";
      absl::StrAppend(&out, "{\"label_index\":", f.label_index, ",\"name\":", JsonString(f.name),
                      ",\"start_ns\":", f.start_ns, ",\"end_ns\":", f.end_ns,
                      ",\"detected\":", f.detected ? "true" : "false",
                      ",\"detected_by_open_episode\":", f.detected_by_open_episode ? "true" : "false",
                      ",\"delay_s\":", f.detected ? Seconds(f.delay_ns) : std::string("null"),
                      ",\"alarms_in_window\":", f.alarms_in_window, "}");
    }
    absl::StrAppend(&out, "],\"faults_not_scored\":", r.faults_not_scored,
                    ",\"faults_detected\":", r.FaultsDetected(), ",\"mean_delay_s\":", num(r.MeanDelaySeconds()),
                    ",\"false_alarms\":", r.false_alarms, ",\"false_alarms_per_hour\":", num(r.FalseAlarmsPerHour()),
                    ",\"transient_alarms\":", r.transient_alarms, ",\"fault_window_alarms\":", r.fault_window_alarms,
                    ",\"episodes_not_scored\":", r.episodes_not_scored, ",\"scored_s\":", Seconds(r.scored_ns),
                    ",\"fault_free_s\":", Seconds(r.fault_free_ns));
    absl::StrAppend(&out, ",\"pointwise\":{\"tp\":", c.true_positives, ",\"fp\":", c.false_positives,
                    ",\"tn\":", c.true_negatives, ",\"fn\":", c.false_negatives, ",\"precision\":", num(c.Precision()),
                    ",\"recall\":", num(c.Recall()), ",\"f1\":", num(c.F1()),
                    ",\"far_percent\":", num(c.FalseAlarmRatePercent()),
                    ",\"mar_percent\":", num(c.MissedAlarmRatePercent()), "}");
    absl::StrAppend(&out, ",\"nab\":{\"windows\":", r.nab.windows, ",\"true_positives\":", r.nab.true_positives,
                    ",\"false_negatives\":", r.nab.false_negatives, ",\"false_positives\":", r.nab.false_positives,
                    ",\"ignored_detections\":", r.nab.ignored_detections, ",\"scores\":{");
    for (size_t p = 0; p < r.nab.profiles.size(); ++p) {
      if (p > 0) out += ",";
      absl::StrAppend(&out, JsonString(r.nab.profiles[p].profile), ":", num(r.nab.profiles[p].Normalized()));
    }
    out += "}}}";
  }
  out += "]}\n";
  std::fputs(out.c_str(), stdout);
}

int UsageError(const std::string& message) {
  std::fprintf(stderr, "hotfire evaluate: %s\n", message.c_str());
  return 2;
}

int Failure(const absl::Status& status) {
  std::fprintf(stderr, "hotfire evaluate: %s\n", std::string(status.message()).c_str());
  return 1;
}

}  // namespace

int EvaluateCommand(const std::vector<std::string>& args) {
  if (!args.empty()) return UsageError(absl::StrCat("unexpected argument '", args.front(), "'"));
  const std::string episodes_path = absl::GetFlag(FLAGS_episodes);
  const std::string labels_path = absl::GetFlag(FLAGS_labels);
  const std::string recording_path = absl::GetFlag(FLAGS_recording);
  if (episodes_path.empty()) return UsageError("--episodes is required (CSV written by `hotfire detect`)");
  if (labels_path.empty()) return UsageError("--labels is required");
  if (recording_path.empty()) return UsageError("--recording is required (it gives the time axis)");
  const std::string format = absl::GetFlag(FLAGS_eval_format);
  if (format != "text" && format != "csv" && format != "json") {
    return UsageError(absl::StrCat("--eval_format: must be text, csv or json, got '", format, "'"));
  }
  eval::ScoringOptions options;
  const std::string function = absl::GetFlag(FLAGS_eval_nab_function);
  if (function == "skab") {
    options.nab_score_function = eval::NabScoreFunction::kSkab;
  } else if (function == "nab_sigmoid") {
    options.nab_score_function = eval::NabScoreFunction::kNabSigmoid;
  } else {
    return UsageError(absl::StrCat("--eval_nab_function: must be skab or nab_sigmoid, got '", function, "'"));
  }
  const int64_t skip_samples = absl::GetFlag(FLAGS_eval_skip_samples);
  if (skip_samples < 0) return UsageError(absl::StrCat("--eval_skip_samples: must be >= 0, got ", skip_samples));
  absl::StatusOr<int64_t> scored_from = SecondsToNs(absl::GetFlag(FLAGS_eval_scored_from_s), "eval_scored_from_s");
  absl::StatusOr<int64_t> grace = SecondsToNs(absl::GetFlag(FLAGS_eval_grace_s), "eval_grace_s");
  absl::StatusOr<int64_t> window = SecondsToNs(absl::GetFlag(FLAGS_eval_nab_window_s), "eval_nab_window_s");
  for (const absl::StatusOr<int64_t>* s : {&scored_from, &grace, &window}) {
    if (!s->ok()) return UsageError(std::string(s->status().message()));
  }
  if (*grace < 0) return UsageError(absl::StrCat("--eval_grace_s: must be >= 0, got ", absl::GetFlag(FLAGS_eval_grace_s)));
  if (*window <= 0) {
    return UsageError(absl::StrCat("--eval_nab_window_s: must be > 0, got ", absl::GetFlag(FLAGS_eval_nab_window_s)));
  }
  options.detection_grace_ns = *grace;
  options.nab_window_ns = *window;

  absl::StatusOr<std::vector<formats::AlarmEpisode>> episodes = formats::ReadEpisodesCsv(episodes_path);
  if (!episodes.ok()) return Failure(episodes.status());
  absl::StatusOr<Labels> labels = formats::ReadLabelsCsv(labels_path);
  if (!labels.ok()) return Failure(labels.status());
  absl::StatusOr<Recording> recording = formats::ReadRecordingCsv(recording_path);
  if (!recording.ok()) return Failure(recording.status());

  options.scored_from_ns = *scored_from;
  if (skip_samples > 0) {
    const int64_t n = recording->size();
    const int64_t first_scored = skip_samples < n ? recording->time_ns[skip_samples]
                                 : n > 0          ? recording->time_ns.back() + 1
                                                  : std::numeric_limits<int64_t>::min();
    options.scored_from_ns = std::max(options.scored_from_ns, first_scored);
  }
  absl::StatusOr<eval::EpisodeScorer> scorer = eval::EpisodeScorer::Create(options);
  // The options come from flags: a bad value is a usage error naming the field.
  if (!scorer.ok()) return UsageError(absl::StrCat("bad evaluation option: ", scorer.status().message()));

  // Episodes grouped by detector, in name order; direction does not matter for scoring.
  std::map<std::string, std::vector<eval::Episode>> by_detector;
  const std::string wanted = absl::GetFlag(FLAGS_eval_detector);
  for (absl::string_view name : absl::StrSplit(wanted, ',', absl::SkipEmpty())) {
    by_detector[std::string(name.data(), name.size())];  // scored even without episodes
  }
  // With --config, every detector of the run is scored, the silent ones included: a detector
  // that raised nothing must show up as having missed the faults, not vanish from the table.
  const std::string config_path = absl::GetFlag(FLAGS_config);
  if (wanted.empty() && !config_path.empty()) {
    absl::StatusOr<RunConfig> config = formats::ReadRunConfigJson(config_path);
    if (!config.ok()) return Failure(config.status());
    for (const DetectorConfig& d : config->detectors) by_detector[d.name];
  }
  for (const formats::AlarmEpisode& e : *episodes) {
    if ((!wanted.empty() || !config_path.empty()) && by_detector.find(e.detector) == by_detector.end()) continue;
    by_detector[e.detector].push_back({e.start_ns, e.end_ns});
  }

  std::vector<DetectorScore> scores;
  for (const auto& [detector, detector_episodes] : by_detector) {
    absl::StatusOr<eval::RunScore> score = scorer->Score(*labels, recording->time_ns, detector_episodes);
    if (!score.ok()) {
      return Failure(absl::Status(score.status().code(),
                                  absl::StrCat("detector '", detector, "': ", score.status().message())));
    }
    scores.push_back({detector, *std::move(score)});
  }
  if (scores.empty()) {
    std::fprintf(stderr, "hotfire evaluate: %s has no episodes; name detectors with --eval_detector to score "
                         "them as silent\n", episodes_path.c_str());
  }

  if (format == "text") {
    PrintText(scores, scorer->options());
  } else if (format == "csv") {
    PrintCsv(scores, scorer->options());
  } else {
    PrintJson(scores, scorer->options());
  }
  return std::fflush(stdout) == 0 ? 0 : Failure(absl::DataLossError("cannot write to standard output"));
}

}  // namespace hotfire::cli
