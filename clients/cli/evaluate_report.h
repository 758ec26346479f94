// `hotfire evaluate`'s output: one run's scores, or many runs' scores and their pooled rows, as
// text, CSV or JSON (docs/evaluation.md lists every field). Writes to stdout; thread-compatible.
//
// NAB appears under both detection conventions, named as such: "starts" (episode start times)
// and "edges" (the predicted series' changes, SKAB's leaderboard): CSV columns
// nab_starts_<profile> and nab_edges_<profile>; JSON objects "nab" (starts; the name scripts
// already read) and "nab_edges", each with its "convention", and the same flat keys as the CSV.
#ifndef HOTFIRE_CLIENTS_CLI_EVALUATE_REPORT_H_
#define HOTFIRE_CLIENTS_CLI_EVALUATE_REPORT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "hotfire/eval/aggregate.h"
#include "hotfire/eval/episode_scorer.h"
#include "hotfire/eval/run_list.h"

namespace hotfire::cli {

enum class ReportFormat { kText, kCsv, kJson };

struct DetectorScore {
  std::string detector;
  eval::RunScore score;
};

struct RunReport {
  eval::RunFiles files;
  int64_t scored_from_ns = 0;          // this run's, after --skip_samples
  std::vector<DetectorScore> detectors;  // in detector name order, the same names in every run
};

struct PooledDetector {
  std::string detector;
  eval::SkabAggregate skab;         // point-wise counts and NAB pooled as SKAB pools
  eval::DetectionSummary summary;   // faults, delays, false alarms pooled
};

// One run, as `hotfire evaluate --episodes ... --labels ... --recording ...` prints it.
void PrintRunReport(ReportFormat format, const std::vector<DetectorScore>& scores,
                    const eval::ScoringOptions& options);

// Many runs: the pooled rows per detector; per-run rows too in text (one line each) and JSON
// (the full one-run object). `options` are the shared ones (scored_from_ns aside: per run).
void PrintPooledReport(ReportFormat format, const std::vector<PooledDetector>& pooled,
                       const std::vector<RunReport>& runs, const eval::ScoringOptions& options,
                       int64_t skip_samples);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_EVALUATE_REPORT_H_
