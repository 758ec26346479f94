// `hotfire evaluate`: scores the alarm episodes of each detector against a run's labels, or
// pools the scores of many runs as SKAB's leaderboard pools its files.
//
//   hotfire evaluate --episodes=episodes.csv --labels=labels.csv --recording=run.csv
//       [--changepoints=changepoints.csv] [scoring and output flags]
//   hotfire evaluate --runs=LIST.txt | --runs_dir=DIR [scoring and output flags]
//   scoring and output flags: [--scored_from_s=S] [--skip_samples=N] [--grace_s=1]
//       [--nab_window_s=60] [--nab_function=skab|nab_sigmoid]
//       [--detector=a,b] [--config=run.json] [--format=text|csv|json]
//
// The recording gives the time axis (point-wise scoring and scored time); its channels are not
// read. Definitions of every number are in docs/evaluation.md and hotfire/eval/episode_scorer.h;
// the list file's format in hotfire/eval/run_list.h. This file holds the flags (so that --help
// lists them) and the order of work; evaluate_runs.h reads the runs, evaluate_report.h prints.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "command_line.h"
#include "commands.h"
#include "evaluate_report.h"
#include "evaluate_runs.h"
#include "recording_input.h"
#include "hotfire/eval/aggregate.h"
#include "hotfire/eval/episode.h"
#include "hotfire/eval/episode_scorer.h"
#include "hotfire/eval/nab_score.h"
#include "hotfire/eval/run_list.h"
#include "hotfire/formats/episodes_csv.h"
#include "hotfire/formats/labels_csv.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/labels.h"

namespace hotfire::cli {
namespace {

struct EvaluateFlags {
  std::string episodes, labels, recording, changepoints, runs, runs_dir, config, detector;
  double scored_from_s = -std::numeric_limits<double>::infinity();
  int64_t skip_samples = 0;
  double grace_s = 1.0;
  double nab_window_s = 60.0;
  std::string nab_function = "skab";
  std::string format = "text";
  bool quiet = false;
  std::string timezone;
};

void AddFlags(CLI::App& app, EvaluateFlags* f) {
  app.add_option("--episodes", f->episodes, "one run: CSV of alarm episodes (written by `hotfire detect`)");
  app.add_option("--labels", f->labels, "one run: CSV labels, start_ns,end_ns,kind,name");
  app.add_option("--recording", f->recording, "one run: the CSV recording (it gives the time axis; channels unread)");
  AddTimezoneFlag(app, &f->timezone);
  app.add_option("--changepoints", f->changepoints,
                 "one run: a labels CSV whose fault labels' starts and ends are NAB's changepoints instead of "
                 "--labels' (SKAB's changepoint column as zero-length fault labels)");
  app.add_option("--runs", f->runs,
                 "score many runs and pool them (instead of --episodes/--labels/--recording): a list file with one "
                 "run per line, `recording labels episodes [changepoints]`, paths separated by spaces or tabs (no "
                 "spaces inside a path), relative to the list file's folder; '#' starts a comment, empty lines are "
                 "skipped");
  app.add_option("--runs_dir", f->runs_dir,
                 "score many runs and pool them: every subfolder of this folder holding recording.csv, labels.csv "
                 "and episodes.csv (what simulate --out_dir and detect --out_dir write) is a run, with "
                 "changepoints.csv used when present");
  app.add_option("--scored_from_s", f->scored_from_s,
                 "samples, episodes and changepoints before this recording time (s) are not scored");
  app.add_option("--skip_samples", f->skip_samples,
                 "the first N samples of each recording are not scored (SKAB: 400); with --scored_from_s, the later "
                 "of the two applies");
  app.add_option("--grace_s", f->grace_s, "an episode starting up to this long after a fault's end still detects it (s)");
  app.add_option("--nab_window_s", f->nab_window_s, "NAB window to the right of each changepoint (s)");
  app.add_option("--nab_function", f->nab_function,
                 "NAB true-positive curve: skab (SKAB/tsad) or nab_sigmoid (Lavin & Ahmad 2015)");
  app.add_option("--detector", f->detector,
                 "comma-separated detector names to score (default: every detector of --config, or else every "
                 "detector in the episodes); a named detector without episodes is scored as silent");
  app.add_option("--config", f->config, "JSON run configuration: its detectors are the ones scored");
  app.add_option("--format", f->format, "output format: text, csv or json (one JSON document on stdout)");
  app.add_flag("--quiet", f->quiet, "print nothing on stderr but errors");
}

// Seconds from a flag as int64 nanoseconds; +-inf saturate (an unbounded scored_from).
absl::StatusOr<int64_t> SecondsToNs(double seconds, const char* flag) {
  if (std::isnan(seconds)) return absl::InvalidArgumentError(absl::StrCat("--", flag, ": must be a number, got nan"));
  constexpr double kLimit = 9.2e9;  // |seconds| beyond this does not fit int64 nanoseconds
  if (seconds <= -kLimit) return std::numeric_limits<int64_t>::min();
  if (seconds >= kLimit) return std::numeric_limits<int64_t>::max();
  return static_cast<int64_t>(std::llround(seconds * 1e9));
}

int Usage(const std::string& message) {
  std::fprintf(stderr, "hotfire evaluate: %s\n", message.c_str());
  return 2;
}

int Failure(const absl::Status& status) {
  std::fprintf(stderr, "hotfire evaluate: %s\n", std::string(status.message()).c_str());
  return 1;
}

// What the flags say, checked once: a bad value is a usage error naming the flag.
struct Settings {
  ReportFormat format = ReportFormat::kText;
  eval::ScoringOptions options;  // scored_from_ns from --scored_from_s; per run see ScoredFrom
  int64_t skip_samples = 0;
};

absl::StatusOr<Settings> SettingsFromFlags(const EvaluateFlags& f) {
  Settings s;
  const std::string& format = f.format;
  if (format == "text") {
    s.format = ReportFormat::kText;
  } else if (format == "csv") {
    s.format = ReportFormat::kCsv;
  } else if (format == "json") {
    s.format = ReportFormat::kJson;
  } else {
    return absl::InvalidArgumentError(absl::StrCat("--format: must be text, csv or json, got '", format, "'"));
  }
  const std::string& function = f.nab_function;
  if (function == "skab") {
    s.options.nab_score_function = eval::NabScoreFunction::kSkab;
  } else if (function == "nab_sigmoid") {
    s.options.nab_score_function = eval::NabScoreFunction::kNabSigmoid;
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("--nab_function: must be skab or nab_sigmoid, got '", function, "'"));
  }
  s.skip_samples = f.skip_samples;
  if (s.skip_samples < 0) {
    return absl::InvalidArgumentError(absl::StrCat("--skip_samples: must be >= 0, got ", s.skip_samples));
  }
  absl::StatusOr<int64_t> scored_from = SecondsToNs(f.scored_from_s, "scored_from_s");
  absl::StatusOr<int64_t> grace = SecondsToNs(f.grace_s, "grace_s");
  absl::StatusOr<int64_t> window = SecondsToNs(f.nab_window_s, "nab_window_s");
  for (const absl::StatusOr<int64_t>* v : {&scored_from, &grace, &window}) {
    if (!v->ok()) return v->status();
  }
  if (*grace < 0) {
    return absl::InvalidArgumentError(absl::StrCat("--grace_s: must be >= 0, got ", f.grace_s));
  }
  if (*window <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("--nab_window_s: must be > 0, got ", f.nab_window_s));
  }
  s.options.scored_from_ns = *scored_from;
  s.options.detection_grace_ns = *grace;
  s.options.nab_window_ns = *window;
  // The remaining checks (profiles, curve) are the scorer's; run them now so that a bad option is
  // a usage error before any file is read.
  if (absl::StatusOr<eval::EpisodeScorer> scorer = eval::EpisodeScorer::Create(s.options); !scorer.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("bad evaluation option: ", scorer.status().message()));
  }
  return s;
}

// The run's scored_from: --scored_from_s, or the time of sample --skip_samples when
// later (each run has its own clock, so with many runs this is per run).
int64_t ScoredFrom(const Settings& settings, const std::vector<int64_t>& times) {
  int64_t scored_from = settings.options.scored_from_ns;
  if (settings.skip_samples > 0) {
    const int64_t n = static_cast<int64_t>(times.size());
    const int64_t first_scored = settings.skip_samples < n ? times[settings.skip_samples]
                                 : n > 0                   ? times.back() + 1
                                                           : std::numeric_limits<int64_t>::min();
    scored_from = std::max(scored_from, first_scored);
  }
  return scored_from;
}

// The detectors to score when they are named (--detector, else every detector of --config);
// empty when neither flag is given and the episodes decide. A named detector without episodes is
// scored as silent: a detector that raised nothing must show up as having missed the faults.
absl::StatusOr<std::set<std::string>> NamedDetectors(const EvaluateFlags& f) {
  std::set<std::string> names;
  const std::string& wanted = f.detector;
  for (absl::string_view name : absl::StrSplit(wanted, ',', absl::SkipEmpty())) {
    names.insert(std::string(name.data(), name.size()));
  }
  const std::string& config_path = f.config;
  if (wanted.empty() && !config_path.empty()) {
    absl::StatusOr<RunConfig> config = formats::ReadRunConfigJson(config_path);
    if (!config.ok()) return config.status();
    for (const DetectorConfig& d : config->detectors) names.insert(d.name);
  }
  return names;
}

bool DetectorsAreNamed(const EvaluateFlags& f) { return !f.detector.empty() || !f.config.empty(); }

// Every detector of `names` on one run, in name order.
absl::StatusOr<std::vector<DetectorScore>> ScoreRun(const eval::EpisodeScorer& scorer, const RunInputs& run,
                                                    const std::vector<int64_t>& times,
                                                    const std::set<std::string>& names) {
  std::vector<DetectorScore> scores;
  const std::vector<eval::Episode> none;
  for (const std::string& detector : names) {
    const auto it = run.episodes.find(detector);
    const Labels* changepoints = run.changepoints.has_value() ? &*run.changepoints : nullptr;
    absl::StatusOr<eval::RunScore> score =
        scorer.Score(run.labels, times, it == run.episodes.end() ? none : it->second, changepoints);
    if (!score.ok()) {
      return absl::Status(score.status().code(), absl::StrCat("detector '", detector, "': ", score.status().message()));
    }
    scores.push_back({detector, *std::move(score)});
  }
  return scores;
}

int FinishOutput() {
  return std::fflush(stdout) == 0 ? 0 : Failure(absl::DataLossError("cannot write to standard output"));
}

int EvaluateOneRun(const EvaluateFlags& f, const Settings& settings) {
  eval::RunFiles files{.name = "run", .source = "flags", .recording = f.recording, .labels = f.labels,
                       .episodes = f.episodes, .changepoints = f.changepoints};
  if (files.episodes.empty()) return Usage("--episodes is required (CSV written by `hotfire detect`), or --runs / --runs_dir");
  if (files.labels.empty()) return Usage("--labels is required");
  if (files.recording.empty()) return Usage("--recording is required (it gives the time axis)");

  // The readers' messages name the file, so one run's errors need no run prefix.
  RunInputs run;
  run.files = files;
  absl::StatusOr<std::vector<formats::AlarmEpisode>> episodes = formats::ReadEpisodesCsv(files.episodes);
  if (!episodes.ok()) return Failure(episodes.status());
  absl::StatusOr<Labels> labels = formats::ReadLabelsCsv(files.labels);
  if (!labels.ok()) return Failure(labels.status());
  run.labels = *std::move(labels);
  if (!files.changepoints.empty()) {
    absl::StatusOr<Labels> changepoints = formats::ReadLabelsCsv(files.changepoints);
    if (!changepoints.ok()) return Failure(changepoints.status());
    run.changepoints = *std::move(changepoints);
  }
  absl::StatusOr<Recording> recording = ReadWholeRecordingFile(files.recording, f.timezone);
  if (!recording.ok()) return Failure(recording.status());

  absl::StatusOr<std::set<std::string>> names = NamedDetectors(f);
  if (!names.ok()) return Failure(names.status());
  const bool named = DetectorsAreNamed(f);
  for (const formats::AlarmEpisode& e : *episodes) {
    if (named && !names->contains(e.detector)) continue;
    names->insert(e.detector);
    run.episodes[e.detector].push_back({e.start_ns, e.end_ns});
  }

  eval::ScoringOptions options = settings.options;
  options.scored_from_ns = ScoredFrom(settings, recording->time_ns);
  absl::StatusOr<eval::EpisodeScorer> scorer = eval::EpisodeScorer::Create(options);
  if (!scorer.ok()) return Usage(absl::StrCat("bad evaluation option: ", scorer.status().message()));
  absl::StatusOr<std::vector<DetectorScore>> scores = ScoreRun(*scorer, run, recording->time_ns, *names);
  if (!scores.ok()) return Failure(scores.status());
  if (scores->empty() && !f.quiet) {
    std::fprintf(stderr, "hotfire evaluate: %s has no episodes; name detectors with --detector to score "
                         "them as silent\n", files.episodes.c_str());
  }
  PrintRunReport(settings.format, *scores, scorer->options());
  return FinishOutput();
}

int EvaluateManyRuns(const EvaluateFlags& f, const Settings& settings) {
  const std::string& list = f.runs;
  const std::string& dir = f.runs_dir;
  const std::pair<const char*, std::string> one_run_flags[] = {
      {"episodes", f.episodes}, {"labels", f.labels}, {"recording", f.recording}, {"changepoints", f.changepoints}};
  for (const auto& [flag, value] : one_run_flags) {
    if (!value.empty()) {
      return Usage(absl::StrCat("--", flag, " is for one run; with --runs or --runs_dir each run names its files"));
    }
  }
  absl::StatusOr<std::vector<eval::RunFiles>> files = !list.empty() ? ReadRunList(list) : ListRunFolder(dir);
  if (!files.ok()) return Failure(files.status());

  // The small files of every run first: the detectors of all runs must be known before scoring,
  // so that a detector silent in one run is scored there as having missed its faults.
  std::vector<RunInputs> inputs;
  for (const eval::RunFiles& f : *files) {
    absl::StatusOr<RunInputs> run = ReadRunInputs(f);
    if (!run.ok()) return Failure(run.status());
    inputs.push_back(*std::move(run));
  }
  absl::StatusOr<std::set<std::string>> names = NamedDetectors(f);
  if (!names.ok()) return Failure(names.status());
  if (!DetectorsAreNamed(f)) {
    for (const RunInputs& run : inputs) {
      for (const auto& [detector, episodes] : run.episodes) names->insert(detector);
    }
  }
  if (names->empty()) {
    return Failure(absl::InvalidArgumentError(
        "no run has episodes; name detectors with --detector to score them as silent"));
  }

  // One recording at a time: only its sample times are kept, and only while it is scored.
  std::vector<RunReport> reports;
  std::map<std::string, std::vector<eval::RunScore>> by_detector;
  for (const RunInputs& run : inputs) {
    absl::StatusOr<std::vector<int64_t>> times = ReadRunSampleTimes(run.files, f.timezone);
    if (!times.ok()) return Failure(times.status());
    eval::ScoringOptions options = settings.options;
    options.scored_from_ns = ScoredFrom(settings, *times);
    absl::StatusOr<eval::EpisodeScorer> scorer = eval::EpisodeScorer::Create(options);
    if (!scorer.ok()) return Usage(absl::StrCat("bad evaluation option: ", scorer.status().message()));
    absl::StatusOr<std::vector<DetectorScore>> scores = ScoreRun(*scorer, run, *times, *names);
    if (!scores.ok()) return Failure(RunError(run.files, scores.status()));
    for (const DetectorScore& d : *scores) by_detector[d.detector].push_back(d.score);
    reports.push_back({run.files, options.scored_from_ns, *std::move(scores)});
  }

  std::vector<PooledDetector> pooled;
  for (const auto& [detector, runs] : by_detector) {
    absl::StatusOr<eval::SkabAggregate> skab = eval::AggregateSkab(runs);
    if (!skab.ok()) return Failure(skab.status());  // one set of profiles for all runs: cannot happen
    pooled.push_back({detector, *std::move(skab), eval::SummarizeDetections(runs)});
  }
  PrintPooledReport(settings.format, pooled, reports, settings.options, settings.skip_samples);
  return FinishOutput();
}

}  // namespace

int EvaluateCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp(
      "hotfire evaluate",
      "Scores alarm episodes against labels (detection, delay, false alarms, F1/FAR/MAR, NAB both ways): one run "
      "(--episodes, --labels, --recording) or many pooled (--runs or --runs_dir). Definitions: docs/evaluation.md.");
  EvaluateFlags flags;
  AddFlags(*app, &flags);
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  absl::StatusOr<Settings> settings = SettingsFromFlags(flags);
  if (!settings.ok()) return Usage(std::string(settings.status().message()));
  if (!flags.runs.empty() && !flags.runs_dir.empty()) return Usage("--runs and --runs_dir: give one of them, not both");
  if (flags.runs.empty() && flags.runs_dir.empty()) return EvaluateOneRun(flags, *settings);
  return EvaluateManyRuns(flags, *settings);
}

}  // namespace hotfire::cli
