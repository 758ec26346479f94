#include "evaluate_report.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <system_error>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "hotfire/formats/json_writer.h"

namespace hotfire::cli {
namespace {

// Shortest text that reads back as the same double; `nan_text` for NaN.
std::string Number(double value, const char* nan_text) {
  if (std::isnan(value)) return nan_text;
  char buffer[64];
  const std::to_chars_result r = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return r.ec == std::errc() ? std::string(buffer, r.ptr) : absl::StrFormat("%.17g", value);
}

std::string Seconds(int64_t ns) { return Number(static_cast<double>(ns) / eval::kNanosPerSecond, "nan"); }

std::string Fixed(double value, int decimals) {
  return std::isnan(value) ? std::string("n/a") : absl::StrFormat("%.*f", decimals, value);
}

std::string ScoredFrom(int64_t ns) {
  return ns == std::numeric_limits<int64_t>::min() ? std::string("null") : Seconds(ns);
}

// The two detection conventions of NAB, as every output names them.
struct NabView {
  const char* key;         // CSV/JSON prefix: nab_starts_<profile>, nab_edges_<profile>
  const char* convention;  // JSON "convention"
  const char* text;        // text label
};
constexpr NabView kStarts{"nab_starts", "episode_starts", "NAB by episode starts"};
constexpr NabView kEdges{"nab_edges", "prediction_edges", "NAB by prediction edges (SKAB leaderboard)"};

void PrintNabText(const NabView& view, const eval::NabResult& nab, const eval::ScoringOptions& options) {
  std::printf("  %s (%s s windows, %lld changepoints, TP %lld FN %lld FP %lld):", view.text,
              Seconds(options.nab_window_ns).c_str(), static_cast<long long>(nab.windows),
              static_cast<long long>(nab.true_positives), static_cast<long long>(nab.false_negatives),
              static_cast<long long>(nab.false_positives));
  for (const eval::NabProfileScore& p : nab.profiles) {
    std::printf("  %s %s", p.profile.c_str(), Fixed(p.Normalized(), 2).c_str());
  }
  std::printf("\n");
}

void PrintPointwiseText(const eval::PointwiseCounts& c) {
  std::printf("  point-wise: TP %lld  FP %lld  TN %lld  FN %lld  precision %s  recall %s  F1 %s  FAR %s %%  MAR %s %%\n",
              static_cast<long long>(c.true_positives), static_cast<long long>(c.false_positives),
              static_cast<long long>(c.true_negatives), static_cast<long long>(c.false_negatives),
              Fixed(c.Precision(), 3).c_str(), Fixed(c.Recall(), 3).c_str(), Fixed(c.F1(), 3).c_str(),
              Fixed(c.FalseAlarmRatePercent(), 2).c_str(), Fixed(c.MissedAlarmRatePercent(), 2).c_str());
}

void PrintRunText(const std::vector<DetectorScore>& scores, const eval::ScoringOptions& options) {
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
    std::printf("  false alarms: %lld (%s per hour over %s s fault-free), %lld of them in nuisances; transient "
                "alarms: %lld; not scored: %lld\n",
                static_cast<long long>(r.false_alarms), Fixed(r.FalseAlarmsPerHour(), 3).c_str(),
                Fixed(static_cast<double>(r.fault_free_ns) / eval::kNanosPerSecond, 3).c_str(),
                static_cast<long long>(r.nuisance_alarms), static_cast<long long>(r.transient_alarms),
                static_cast<long long>(r.episodes_not_scored));
    PrintPointwiseText(r.pointwise);
    PrintNabText(kStarts, r.nab, options);
    PrintNabText(kEdges, r.nab_edges, options);
  }
}

std::vector<std::string> NabHeader(const eval::ScoringOptions& options) {
  std::vector<std::string> header;
  for (const NabView* view : {&kStarts, &kEdges}) {
    for (const eval::NabProfile& p : options.nab_profiles) header.push_back(absl::StrCat(view->key, "_", p.name));
  }
  return header;
}

void AppendNabCells(const eval::NabResult& starts, const eval::NabResult& edges, std::vector<std::string>* row) {
  for (const eval::NabResult* nab : {&starts, &edges}) {
    for (const eval::NabProfileScore& p : nab->profiles) row->push_back(Number(p.Normalized(), "nan"));
  }
}

void AppendPointwiseCells(const eval::PointwiseCounts& c, std::vector<std::string>* row) {
  for (int64_t n : {c.true_positives, c.false_positives, c.true_negatives, c.false_negatives}) {
    row->push_back(absl::StrCat(n));
  }
  for (double v : {c.Precision(), c.Recall(), c.F1(), c.FalseAlarmRatePercent(), c.MissedAlarmRatePercent()}) {
    row->push_back(Number(v, "nan"));
  }
}

void PrintRunCsv(const std::vector<DetectorScore>& scores, const eval::ScoringOptions& options) {
  std::vector<std::string> header = {"detector",         "faults",          "faults_detected",
                                     "faults_not_scored", "mean_delay_s",   "false_alarms",
                                     "nuisance_alarms",  "false_alarms_per_hour", "fault_free_s",
                                     "nuisance_s",       "transient_alarms", "fault_window_alarms",
                                     "episodes_not_scored", "tp",           "fp",
                                     "tn",               "fn",              "precision",
                                     "recall",           "f1",              "far_percent",
                                     "mar_percent",      "nab_windows"};
  for (std::string& h : NabHeader(options)) header.push_back(std::move(h));
  std::printf("%s\n", absl::StrJoin(header, ",").c_str());
  for (const DetectorScore& d : scores) {
    const eval::RunScore& r = d.score;
    std::vector<std::string> row = {d.detector,
                                    absl::StrCat(r.faults.size()),
                                    absl::StrCat(r.FaultsDetected()),
                                    absl::StrCat(r.faults_not_scored),
                                    Number(r.MeanDelaySeconds(), "nan"),
                                    absl::StrCat(r.false_alarms),
                                    absl::StrCat(r.nuisance_alarms),
                                    Number(r.FalseAlarmsPerHour(), "nan"),
                                    Seconds(r.fault_free_ns),
                                    Seconds(r.nuisance_ns),
                                    absl::StrCat(r.transient_alarms),
                                    absl::StrCat(r.fault_window_alarms),
                                    absl::StrCat(r.episodes_not_scored)};
    AppendPointwiseCells(r.pointwise, &row);
    row.push_back(absl::StrCat(r.nab.windows));
    AppendNabCells(r.nab, r.nab_edges, &row);
    std::printf("%s\n", absl::StrJoin(row, ",").c_str());
  }
}

std::string PointwiseJson(const eval::PointwiseCounts& c) {
  return absl::StrCat("{\"tp\":", c.true_positives, ",\"fp\":", c.false_positives, ",\"tn\":", c.true_negatives,
                      ",\"fn\":", c.false_negatives, ",\"precision\":", formats::JsonNumber(c.Precision()),
                      ",\"recall\":", formats::JsonNumber(c.Recall()), ",\"f1\":", formats::JsonNumber(c.F1()),
                      ",\"far_percent\":", formats::JsonNumber(c.FalseAlarmRatePercent()),
                      ",\"mar_percent\":", formats::JsonNumber(c.MissedAlarmRatePercent()), "}");
}

std::string NabJson(const NabView& view, const eval::NabResult& nab) {
  std::string out = absl::StrCat("{\"convention\":\"", view.convention, "\",\"windows\":", nab.windows,
                                 ",\"true_positives\":", nab.true_positives,
                                 ",\"false_negatives\":", nab.false_negatives,
                                 ",\"false_positives\":", nab.false_positives,
                                 ",\"ignored_detections\":", nab.ignored_detections, ",\"scores\":{");
  for (size_t p = 0; p < nab.profiles.size(); ++p) {
    if (p > 0) out += ",";
    absl::StrAppend(&out, formats::JsonQuote(nab.profiles[p].profile), ":", formats::JsonNumber(nab.profiles[p].Normalized()));
  }
  return out + "}}";
}

// "nab":{...},"nab_edges":{...},"nab_starts_<p>":x,...,"nab_edges_<p>":y,...
std::string NabPairJson(const eval::NabResult& starts, const eval::NabResult& edges) {
  std::string out = absl::StrCat("\"nab\":", NabJson(kStarts, starts), ",\"nab_edges\":", NabJson(kEdges, edges));
  for (const auto& [view, nab] : {std::pair{&kStarts, &starts}, std::pair{&kEdges, &edges}}) {
    for (const eval::NabProfileScore& p : nab->profiles) {
      absl::StrAppend(&out, ",\"", view->key, "_", p.profile, "\":", formats::JsonNumber(p.Normalized()));
    }
  }
  return out;
}

std::string DetectorJson(const DetectorScore& d) {
  const eval::RunScore& r = d.score;
  std::string out = absl::StrCat("{\"detector\":", formats::JsonQuote(d.detector), ",\"faults\":[");
  for (size_t k = 0; k < r.faults.size(); ++k) {
    const eval::FaultResult& f = r.faults[k];
    if (k > 0) out += ",";
    absl::StrAppend(&out, "{\"label_index\":", f.label_index, ",\"name\":", formats::JsonQuote(f.name),
                    ",\"start_ns\":", f.start_ns, ",\"end_ns\":", f.end_ns,
                    ",\"detected\":", f.detected ? "true" : "false",
                    ",\"detected_by_open_episode\":", f.detected_by_open_episode ? "true" : "false",
                    ",\"delay_s\":", f.detected ? Seconds(f.delay_ns) : std::string("null"),
                    ",\"alarms_in_window\":", f.alarms_in_window, "}");
  }
  absl::StrAppend(&out, "],\"faults_not_scored\":", r.faults_not_scored, ",\"faults_detected\":", r.FaultsDetected(),
                  ",\"mean_delay_s\":", formats::JsonNumber(r.MeanDelaySeconds()), ",\"false_alarms\":", r.false_alarms,
                  ",\"nuisance_alarms\":", r.nuisance_alarms,
                  ",\"false_alarms_per_hour\":", formats::JsonNumber(r.FalseAlarmsPerHour()),
                  ",\"transient_alarms\":", r.transient_alarms, ",\"fault_window_alarms\":", r.fault_window_alarms,
                  ",\"episodes_not_scored\":", r.episodes_not_scored, ",\"scored_s\":", Seconds(r.scored_ns),
                  ",\"fault_free_s\":", Seconds(r.fault_free_ns), ",\"nuisance_s\":", Seconds(r.nuisance_ns),
                  ",\"pointwise\":", PointwiseJson(r.pointwise), ",", NabPairJson(r.nab, r.nab_edges), "}");
  return out;
}

std::string OptionsJson(const eval::ScoringOptions& options) {
  return absl::StrCat("\"grace_s\":", Seconds(options.detection_grace_ns),
                      ",\"nab_window_s\":", Seconds(options.nab_window_ns));
}

void PrintRunJson(const std::vector<DetectorScore>& scores, const eval::ScoringOptions& options) {
  std::string out = absl::StrCat("{\"options\":{\"scored_from_s\":", ScoredFrom(options.scored_from_ns), ",",
                                 OptionsJson(options), "},\"detectors\":[");
  for (size_t i = 0; i < scores.size(); ++i) absl::StrAppend(&out, i > 0 ? "," : "", DetectorJson(scores[i]));
  out += "]}\n";
  std::fputs(out.c_str(), stdout);
}

// ---- Many runs ----

void PrintPooledText(const std::vector<PooledDetector>& pooled, const std::vector<RunReport>& runs,
                     const eval::ScoringOptions& options) {
  std::printf("%zu runs pooled (point-wise counts and NAB raw/null/perfect summed over runs, then the ratios)\n",
              runs.size());
  for (const PooledDetector& p : pooled) {
    const eval::DetectionSummary& s = p.summary;
    std::printf("detector %s\n", p.detector.c_str());
    std::printf("  faults: %lld of %lld detected (%s), point-wise F1 %s; delay mean %s s, max %s s\n",
                static_cast<long long>(s.faults_detected), static_cast<long long>(s.faults),
                Fixed(s.probability_of_detection, 3).c_str(), Fixed(p.skab.pointwise.F1(), 3).c_str(),
                Fixed(s.mean_delay_s, 3).c_str(), Fixed(s.max_delay_s, 3).c_str());
    std::printf("  false alarms: %lld (%s per hour over %s s fault-free), %lld of them in nuisances (%s s); "
                "transient alarms: %lld\n",
                static_cast<long long>(s.false_alarms), Fixed(s.false_alarms_per_hour, 3).c_str(),
                Fixed(static_cast<double>(s.fault_free_ns) / eval::kNanosPerSecond, 3).c_str(),
                static_cast<long long>(s.nuisance_alarms),
                Fixed(static_cast<double>(s.nuisance_ns) / eval::kNanosPerSecond, 3).c_str(),
                static_cast<long long>(s.transient_alarms));
    PrintPointwiseText(p.skab.pointwise);
    PrintNabText(kStarts, p.skab.nab, options);
    PrintNabText(kEdges, p.skab.nab_edges, options);
  }
  const std::string profile = options.nab_profiles.front().name;
  std::printf("per run:\n  %-24s %-20s %7s %8s %6s %8s %7s %12s %12s\n", "run", "detector", "faults", "detected",
              "false", "nuisance", "f1", ("starts_" + profile).c_str(), ("edges_" + profile).c_str());
  for (const RunReport& run : runs) {
    for (const DetectorScore& d : run.detectors) {
      const eval::RunScore& r = d.score;
      std::printf("  %-24s %-20s %7zu %8lld %6lld %8lld %7s %12s %12s\n", run.files.name.c_str(), d.detector.c_str(),
                  r.faults.size(), static_cast<long long>(r.FaultsDetected()), static_cast<long long>(r.false_alarms),
                  static_cast<long long>(r.nuisance_alarms), Fixed(r.pointwise.F1(), 3).c_str(),
                  Fixed(r.nab.profiles.front().Normalized(), 2).c_str(),
                  Fixed(r.nab_edges.profiles.front().Normalized(), 2).c_str());
    }
  }
}

// Onset detection and point-wise F1 side by side first: a detector that only flags edges shows
// a high detection rate beside a low F1.
void PrintPooledCsv(const std::vector<PooledDetector>& pooled, const eval::ScoringOptions& options) {
  std::vector<std::string> header = {
      "detector",     "runs",       "faults",           "faults_detected", "probability_of_detection",
      "f1",           "mean_delay_s", "max_delay_s",    "false_alarms",    "nuisance_alarms",
      "false_alarms_per_hour", "fault_free_s", "nuisance_s", "transient_alarms", "tp",
      "fp",           "tn",         "fn",               "precision",       "recall",
      "far_percent",  "mar_percent", "nab_windows"};
  for (std::string& h : NabHeader(options)) header.push_back(std::move(h));
  std::printf("%s\n", absl::StrJoin(header, ",").c_str());
  for (const PooledDetector& p : pooled) {
    const eval::DetectionSummary& s = p.summary;
    const eval::PointwiseCounts& c = p.skab.pointwise;
    std::vector<std::string> row = {p.detector,
                                    absl::StrCat(s.runs),
                                    absl::StrCat(s.faults),
                                    absl::StrCat(s.faults_detected),
                                    Number(s.probability_of_detection, "nan"),
                                    Number(c.F1(), "nan"),
                                    Number(s.mean_delay_s, "nan"),
                                    Number(s.max_delay_s, "nan"),
                                    absl::StrCat(s.false_alarms),
                                    absl::StrCat(s.nuisance_alarms),
                                    Number(s.false_alarms_per_hour, "nan"),
                                    Seconds(s.fault_free_ns),
                                    Seconds(s.nuisance_ns),
                                    absl::StrCat(s.transient_alarms),
                                    absl::StrCat(c.true_positives),
                                    absl::StrCat(c.false_positives),
                                    absl::StrCat(c.true_negatives),
                                    absl::StrCat(c.false_negatives),
                                    Number(c.Precision(), "nan"),
                                    Number(c.Recall(), "nan"),
                                    Number(c.FalseAlarmRatePercent(), "nan"),
                                    Number(c.MissedAlarmRatePercent(), "nan"),
                                    absl::StrCat(p.skab.nab.windows)};
    AppendNabCells(p.skab.nab, p.skab.nab_edges, &row);
    std::printf("%s\n", absl::StrJoin(row, ",").c_str());
  }
}

std::string PooledJson(const PooledDetector& p) {
  const eval::DetectionSummary& s = p.summary;
  return absl::StrCat(
      "{\"detector\":", formats::JsonQuote(p.detector), ",\"runs\":", s.runs, ",\"faults\":", s.faults,
      ",\"faults_detected\":", s.faults_detected, ",\"faults_detected_by_open_episode\":",
      s.faults_detected_by_open_episode, ",\"probability_of_detection\":", formats::JsonNumber(s.probability_of_detection),
      ",\"f1\":", formats::JsonNumber(p.skab.pointwise.F1()), ",\"mean_delay_s\":", formats::JsonNumber(s.mean_delay_s),
      ",\"max_delay_s\":", formats::JsonNumber(s.max_delay_s), ",\"false_alarms\":", s.false_alarms,
      ",\"nuisance_alarms\":", s.nuisance_alarms, ",\"false_alarms_per_hour\":", formats::JsonNumber(s.false_alarms_per_hour),
      ",\"fault_free_s\":", Seconds(s.fault_free_ns), ",\"nuisance_s\":", Seconds(s.nuisance_ns),
      ",\"transient_alarms\":", s.transient_alarms, ",\"pointwise\":", PointwiseJson(p.skab.pointwise), ",",
      NabPairJson(p.skab.nab, p.skab.nab_edges), "}");
}

void PrintPooledJson(const std::vector<PooledDetector>& pooled, const std::vector<RunReport>& runs,
                     const eval::ScoringOptions& options, int64_t skip_samples) {
  std::string out = absl::StrCat("{\"options\":{", OptionsJson(options), ",\"skip_samples\":", skip_samples,
                                 "},\"pooled\":[");
  for (size_t i = 0; i < pooled.size(); ++i) absl::StrAppend(&out, i > 0 ? "," : "", PooledJson(pooled[i]));
  out += "],\"runs\":[";
  for (size_t i = 0; i < runs.size(); ++i) {
    const RunReport& run = runs[i];
    absl::StrAppend(&out, i > 0 ? "," : "", "{\"run\":", formats::JsonQuote(run.files.name),
                    ",\"source\":", formats::JsonQuote(run.files.source), ",\"recording\":", formats::JsonQuote(run.files.recording),
                    ",\"labels\":", formats::JsonQuote(run.files.labels), ",\"episodes\":", formats::JsonQuote(run.files.episodes),
                    ",\"changepoints\":",
                    run.files.changepoints.empty() ? std::string("null") : formats::JsonQuote(run.files.changepoints),
                    ",\"scored_from_s\":", ScoredFrom(run.scored_from_ns), ",\"detectors\":[");
    for (size_t d = 0; d < run.detectors.size(); ++d) absl::StrAppend(&out, d > 0 ? "," : "", DetectorJson(run.detectors[d]));
    out += "]}";
  }
  out += "]}\n";
  std::fputs(out.c_str(), stdout);
}

}  // namespace

void PrintRunReport(ReportFormat format, const std::vector<DetectorScore>& scores,
                    const eval::ScoringOptions& options) {
  switch (format) {
    case ReportFormat::kText: PrintRunText(scores, options); return;
    case ReportFormat::kCsv: PrintRunCsv(scores, options); return;
    case ReportFormat::kJson: PrintRunJson(scores, options); return;
  }
}

void PrintPooledReport(ReportFormat format, const std::vector<PooledDetector>& pooled,
                       const std::vector<RunReport>& runs, const eval::ScoringOptions& options,
                       int64_t skip_samples) {
  switch (format) {
    case ReportFormat::kText: PrintPooledText(pooled, runs, options); return;
    case ReportFormat::kCsv: PrintPooledCsv(pooled, options); return;
    case ReportFormat::kJson: PrintPooledJson(pooled, runs, options, skip_samples); return;
  }
}

}  // namespace hotfire::cli
