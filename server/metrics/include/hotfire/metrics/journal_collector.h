// JournalCollector: the session logs' and the commit log's counters (hotfired --data_dir,
// docs/durability.md) as Prometheus series, read from FileSessionStore::stats() when Prometheus
// scrapes (a Collectable: nothing runs between scrapes, and the store's hot path keeps its plain
// counters under its own lock).
//
// Series (docs/metrics.md, "Durability"), all without labels:
//   hotfire_journal_records_appended_total, hotfire_journal_bytes_appended_total (payload bytes),
//   hotfire_journal_append_errors_total, hotfire_journal_tails_cut_total (at recovery),
//   hotfire_journal_open_logs (gauge),
//   hotfire_journal_commit_rounds_total, hotfire_journal_commit_bytes_total,
//   hotfire_journal_commit_seconds_total (write + fdatasync of the rounds),
//   hotfire_journal_group_syncs_total (logs made durable by a round),
//   hotfire_journal_checkpoints_total, hotfire_journal_checkpoint_seconds_total.
// The commit series stay 0 unless --fsync batch. A rate of seconds over a rate of rounds is the
// mean round, the disk's flush latency plus the write.
//
// Thread-safe: `stats` is called on the exposer's thread and must be (FileSessionStore::stats is).
#ifndef HOTFIRE_METRICS_JOURNAL_COLLECTOR_H_
#define HOTFIRE_METRICS_JOURNAL_COLLECTOR_H_

#include <functional>
#include <vector>

#include "hotfire/server/file_session_store.h"
#include "prometheus/collectable.h"
#include "prometheus/metric_family.h"

namespace hotfire::metrics {

class JournalCollector final : public prometheus::Collectable {
 public:
  // `stats` reads the store's counters now (usually [store] { return store->stats(); }).
  explicit JournalCollector(std::function<server::FileSessionStore::Stats()> stats);
  std::vector<prometheus::MetricFamily> Collect() const override;

 private:
  const std::function<server::FileSessionStore::Stats()> stats_;
};

}  // namespace hotfire::metrics

#endif  // HOTFIRE_METRICS_JOURNAL_COLLECTOR_H_
