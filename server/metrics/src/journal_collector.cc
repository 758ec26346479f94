#include "hotfire/metrics/journal_collector.h"

#include <string>
#include <utility>

namespace hotfire::metrics {
namespace {

prometheus::MetricFamily One(std::string name, std::string help, prometheus::MetricType type, double value) {
  prometheus::ClientMetric metric;
  if (type == prometheus::MetricType::Counter) {
    metric.counter.value = value;
  } else {
    metric.gauge.value = value;
  }
  return prometheus::MetricFamily{std::move(name), std::move(help), type, {metric}};
}

}  // namespace

JournalCollector::JournalCollector(std::function<server::FileSessionStore::Stats()> stats) : stats_(std::move(stats)) {}

std::vector<prometheus::MetricFamily> JournalCollector::Collect() const {
  const server::FileSessionStore::Stats s = stats_();
  using prometheus::MetricType;
  const auto n = [](int64_t v) { return static_cast<double>(v); };
  // One row a series: name, help, type, value.
  struct Series {
    const char* name;
    const char* help;
    MetricType type;
    double value;
  };
  const Series series[] = {
      {"hotfire_journal_records_appended_total",
       "Records (batches, controls, creates, closes) appended to the session logs", MetricType::Counter,
       n(s.records_appended)},
      {"hotfire_journal_bytes_appended_total", "Payload bytes of the records appended to the session logs",
       MetricType::Counter, n(s.bytes_appended)},
      {"hotfire_journal_append_errors_total", "Appends that failed (a full disk, an I/O error): the input was refused",
       MetricType::Counter, n(s.append_errors)},
      {"hotfire_journal_tails_cut_total", "Session logs whose torn or corrupt tail was cut at recovery (this start)",
       MetricType::Counter, n(s.tails_cut)},
      {"hotfire_journal_open_logs", "Session logs open for appending", MetricType::Gauge, n(s.open_journals)},
      {"hotfire_journal_commit_rounds_total",
       "Group-commit rounds made durable by one fdatasync of the commit log (--fsync batch)", MetricType::Counter,
       n(s.commits)},
      {"hotfire_journal_commit_bytes_total", "Session-log bytes the rounds wrote into the commit log (--fsync batch)",
       MetricType::Counter, n(s.commit_bytes)},
      {"hotfire_journal_commit_seconds_total",
       "Wall time of the rounds' commits, the write and the fdatasync (--fsync batch)", MetricType::Counter,
       s.commit_seconds},
      {"hotfire_journal_group_syncs_total",
       "Session logs made durable by a round (each round covers every log it took)", MetricType::Counter,
       n(s.group_syncs)},
      {"hotfire_journal_checkpoints_total",
       "Checkpoints: every log written since the last one synced, then the commit log emptied", MetricType::Counter,
       n(s.checkpoints)},
      {"hotfire_journal_checkpoint_seconds_total", "Wall time of the checkpoints; the rounds wait meanwhile",
       MetricType::Counter, s.checkpoint_seconds},
  };
  std::vector<prometheus::MetricFamily> families;
  for (const Series& x : series) families.push_back(One(x.name, x.help, x.type, x.value));
  return families;
}

}  // namespace hotfire::metrics
