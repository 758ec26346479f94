// JournalCollector: every FileSessionStore counter reaches its series, by name, type and value.
#include "hotfire/metrics/journal_collector.h"

#include <map>
#include <string>
#include <vector>

#include "gtest/gtest.h"

namespace hotfire::metrics {
namespace {

TEST(JournalCollectorTest, EveryStoreCounterIsItsOwnSeriesWithItsValue) {
  server::FileSessionStore::Stats stats;
  stats.records_appended = 11;
  stats.bytes_appended = 2222;
  stats.append_errors = 3;
  stats.open_journals = 4;
  stats.tails_cut = 9;
  stats.commits = 55;
  stats.commit_bytes = 6666;
  stats.commit_seconds = 0.25;
  stats.group_syncs = 77;
  stats.checkpoints = 8;
  stats.checkpoint_seconds = 1.5;
  int scrapes = 0;
  const JournalCollector collector([&] {
    ++scrapes;
    return stats;
  });
  const std::vector<prometheus::MetricFamily> families = collector.Collect();
  EXPECT_EQ(scrapes, 1);  // read once per scrape
  std::map<std::string, std::pair<prometheus::MetricType, double>> got;
  for (const prometheus::MetricFamily& family : families) {
    ASSERT_EQ(family.metric.size(), 1u) << family.name;
    EXPECT_FALSE(family.help.empty()) << family.name;
    const prometheus::ClientMetric& m = family.metric[0];
    got[family.name] = {family.type, family.type == prometheus::MetricType::Counter ? m.counter.value : m.gauge.value};
  }
  using prometheus::MetricType;
  const std::map<std::string, std::pair<MetricType, double>> want = {
      {"hotfire_journal_records_appended_total", {MetricType::Counter, 11}},
      {"hotfire_journal_bytes_appended_total", {MetricType::Counter, 2222}},
      {"hotfire_journal_append_errors_total", {MetricType::Counter, 3}},
      {"hotfire_journal_tails_cut_total", {MetricType::Counter, 9}},
      {"hotfire_journal_open_logs", {MetricType::Gauge, 4}},
      {"hotfire_journal_commit_rounds_total", {MetricType::Counter, 55}},
      {"hotfire_journal_commit_bytes_total", {MetricType::Counter, 6666}},
      {"hotfire_journal_commit_seconds_total", {MetricType::Counter, 0.25}},
      {"hotfire_journal_group_syncs_total", {MetricType::Counter, 77}},
      {"hotfire_journal_checkpoints_total", {MetricType::Counter, 8}},
      {"hotfire_journal_checkpoint_seconds_total", {MetricType::Counter, 1.5}},
  };
  EXPECT_EQ(got, want);
}

}  // namespace
}  // namespace hotfire::metrics
