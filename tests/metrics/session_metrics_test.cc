// hotfire::metrics in process: what the session observers put in the registry, against counts
// made independently from the offline engine (RunMonitor over the whole recording), and the
// number of series staying fixed however many sessions come and go.
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "google/protobuf/util/json_util.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_proto.h"
#include "hotfire/metrics/process_collector.h"
#include "hotfire/metrics/service_metrics.h"
#include "hotfire/metrics/stream_activity_collector.h"
#include "hotfire/run_monitor.h"
#include "hotfire/server/session_registry.h"
#include "prometheus/text_serializer.h"

namespace hotfire::metrics {
namespace {

const absl::Time kNow = absl::FromUnixSeconds(1'700'000'000);

struct Reference {
  v1::RunConfig config;
  Recording recording;
};

const Reference& Ref() {
  static const Reference* reference = [] {
    auto* r = new Reference;
    std::ifstream in(std::string(HOTFIRE_SOURCE_DIR) + "/configs/reference_run.json");
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_TRUE(google::protobuf::util::JsonStringToMessage(text.str(), &r->config).ok());
    absl::StatusOr<Recording> recording =
        formats::ReadRecordingCsv(std::string(HOTFIRE_SOURCE_DIR) + "/tests/data/reference_run/recording.csv");
    EXPECT_TRUE(recording.ok()) << recording.status();
    r->recording = *std::move(recording);
    return r;
  }();
  return *reference;
}

class NullStream : public server::StreamSink {
 public:
  void Send(v1::StreamResponse) override {}
  void End(absl::Status) override {}
};

v1::CreateSessionRequest Request(const std::string& run_id) {
  v1::CreateSessionRequest request;
  request.set_run_id(run_id);
  *request.mutable_config() = Ref().config;
  request.mutable_config()->clear_run_id();
  return request;
}

v1::SampleBatch MakeBatch(int64_t first, int64_t count) {
  const Recording& recording = Ref().recording;
  v1::SampleBatch batch;
  batch.set_first_sequence(first);
  batch.mutable_t_ns()->Add(recording.time_ns.begin() + first, recording.time_ns.begin() + first + count);
  for (const v1::Channel& channel : Ref().config.channels()) {
    v1::Column* column = batch.add_columns();
    column->set_channel(channel.name());
    const auto& values = recording.columns[recording.ChannelIndex(channel.name())];
    column->mutable_values()->Add(values.begin() + first, values.begin() + first + count);
  }
  return batch;
}

uint64_t Attach(server::Session& session, server::StreamSink* sink) {
  v1::Attach attach;
  attach.set_has_received_outputs(true);
  attach.set_received_outputs_through(-1);
  absl::StatusOr<uint64_t> id = session.Attach(attach, sink, server::Caller{"t", "bench", "r"}, kNow);
  EXPECT_TRUE(id.ok()) << id.status();
  return id.value_or(0);
}

// The value of the series `name` with exactly `labels` (0 if absent).
double Value(const std::vector<prometheus::MetricFamily>& families, const std::string& name,
             const std::map<std::string, std::string>& labels) {
  for (const prometheus::MetricFamily& family : families) {
    if (family.name != name) continue;
    for (const prometheus::ClientMetric& metric : family.metric) {
      std::map<std::string, std::string> have;
      for (const auto& label : metric.label) have[label.name] = label.value;
      if (have != labels) continue;
      return family.type == prometheus::MetricType::Counter ? metric.counter.value : metric.gauge.value;
    }
  }
  return 0;
}

// Series on the /metrics page: the sample lines of the text exposition.
int SeriesCount(const std::vector<prometheus::MetricFamily>& families) {
  const std::string text = prometheus::TextSerializer().Serialize(families);
  std::istringstream lines(text);
  int count = 0;
  for (std::string line; std::getline(lines, line);) count += !line.empty() && line[0] != '#';
  return count;
}

std::vector<prometheus::MetricFamily> CollectAll(ServiceMetrics& metrics, const StreamActivityCollector& activity) {
  std::vector<prometheus::MetricFamily> families = metrics.registry()->Collect();
  for (prometheus::MetricFamily& f : activity.Collect()) families.push_back(std::move(f));
  for (prometheus::MetricFamily& f : ProcessCollector().Collect()) families.push_back(std::move(f));
  return families;
}

TEST(SessionMetricsTest, CountsEqualTheOfflineEngineOverTheReferenceRun) {
  ServiceMetrics metrics;
  server::RegistryOptions options;
  options.observers = &metrics;
  server::SessionRegistry registry(options, server::SessionLimits{});
  auto created = registry.Create("demo", server::TenantAllowance{}, Request("ref"), kNow);
  ASSERT_TRUE(created.ok()) << created.status();
  server::Session& session = *created->session;
  NullStream stream;
  const uint64_t attachment = Attach(session, &stream);
  const int64_t n = Ref().recording.size();
  for (int64_t first = 0; first < n; first += 1000) {
    ASSERT_TRUE(session.ProcessBatch(attachment, MakeBatch(first, std::min<int64_t>(1000, n - first)), kNow).ok());
  }
  // A resend of the last batch (a resume) and a batch that skips ahead (rejected).
  ASSERT_TRUE(session.ProcessBatch(attachment, MakeBatch(n - 1000, 1000), kNow).ok());
  v1::SampleBatch gap = MakeBatch(0, 10);
  gap.set_first_sequence(n + 5);
  ASSERT_TRUE(session.ProcessBatch(attachment, gap, kNow).ok());

  // The independent count: the offline engine over the whole recording.
  absl::StatusOr<RunConfig> core = formats::RunConfigFromProto(Ref().config);
  ASSERT_TRUE(core.ok());
  absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(*core);
  ASSERT_TRUE(monitor.ok());
  std::vector<std::span<const double>> columns;
  for (const ChannelConfig& channel : core->channels) {
    columns.emplace_back(Ref().recording.columns[Ref().recording.ChannelIndex(channel.name)]);
  }
  std::vector<DetectorOutput> rows;
  std::vector<AlarmEvent> events;
  monitor->StepBatch(Ref().recording.time_ns, columns, &rows, &events);
  const std::vector<std::string> kinds = session.detector_kinds();
  std::map<std::string, int> raised;
  for (const AlarmEvent& e : events) raised[kinds[e.detector]] += e.kind == AlarmEvent::Kind::kRaised;
  std::map<std::pair<std::string, std::string>, int> invalid;
  const int d_count = monitor->detector_count();
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].state == DetectorState::kInputInvalid) {
      ++invalid[{kinds[i % d_count], std::string(InputFaultName(rows[i].input_fault))}];
    }
  }
  ASSERT_GT(invalid.size(), 0u);

  const auto families = metrics.registry()->Collect();
  EXPECT_EQ(Value(families, "hotfire_samples_accepted_total", {{"tenant", "demo"}}), n);
  EXPECT_EQ(Value(families, "hotfire_samples_duplicate_total", {{"tenant", "demo"}}), 1000);
  EXPECT_EQ(Value(families, "hotfire_samples_rejected_total", {{"tenant", "demo"}, {"reason", "sequence_gap"}}), 10);
  EXPECT_EQ(Value(families, "hotfire_batches_rejected_total", {{"tenant", "demo"}, {"reason", "sequence_gap"}}), 1);
  EXPECT_EQ(Value(families, "hotfire_batches_processed_total", {{"tenant", "demo"}}), (n + 999) / 1000);
  EXPECT_EQ(Value(families, "hotfire_stream_attaches_total", {{"tenant", "demo"}, {"kind", "first"}}), 1);
  for (const std::string kind : {"rls", "ekf", "redline", "signal"}) {
    EXPECT_EQ(Value(families, "hotfire_alarms_raised_total", {{"tenant", "demo"}, {"detector_kind", kind}}),
              raised[kind])
        << kind;
  }
  for (const auto& [key, count] : invalid) {
    EXPECT_EQ(Value(families, "hotfire_detector_invalid_inputs_total",
                    {{"tenant", "demo"}, {"detector_kind", key.first}, {"fault", key.second}}),
              count)
        << key.first << " " << key.second;
  }
  // The last sample's states (the run ends disarmed at 56 s): one detector of each kind, each
  // counted once.
  for (int d = 0; d < d_count; ++d) {
    const DetectorOutput& last = rows[rows.size() - d_count + d];
    EXPECT_EQ(Value(families, "hotfire_detectors",
                    {{"tenant", "demo"}, {"detector_kind", kinds[d]}, {"state", std::string(DetectorStateName(last.state))}}),
              1)
        << kinds[d];
  }
  EXPECT_EQ(Value(families, "hotfire_sessions_open", {{"tenant", "demo"}}), 1);

  // Closing takes the session's detectors out of the summed gauges.
  ASSERT_TRUE(registry.Close("demo", session.session_id(), "done", kNow).ok());
  const auto after = metrics.registry()->Collect();
  EXPECT_EQ(Value(after, "hotfire_sessions_open", {{"tenant", "demo"}}), 0);
  EXPECT_EQ(Value(after, "hotfire_sessions_closed_total", {{"tenant", "demo"}, {"state", "closed"}}), 1);
  for (int d = 0; d < d_count; ++d) {
    for (int s = 0; s < kDetectorStateCount; ++s) {
      EXPECT_EQ(Value(after, "hotfire_detectors",
                      {{"tenant", "demo"},
                       {"detector_kind", kinds[d]},
                       {"state", std::string(DetectorStateName(static_cast<DetectorState>(s)))}}),
                0);
    }
  }
}

TEST(SessionMetricsTest, SeriesStayWithinAFixedBoundOverAThousandSessions) {
  ServiceMetrics metrics;
  server::RegistryOptions options;
  options.observers = &metrics;
  options.idle_timeout = absl::Minutes(1);
  server::SessionRegistry registry(options, server::SessionLimits{});
  StreamActivityCollector activity(&registry, StreamActivityOptions{}, [] { return kNow; });
  NullStream stream;
  int after_ten = 0;
  for (int i = 0; i < 1000; ++i) {
    const std::string tenant = i % 2 == 0 ? "demo" : "mascotte";
    auto created = registry.Create(tenant, server::TenantAllowance{}, Request("run-" + std::to_string(i)), kNow);
    ASSERT_TRUE(created.ok()) << created.status();
    server::Session& session = *created->session;
    const uint64_t attachment = Attach(session, &stream);
    ASSERT_TRUE(session.ProcessBatch(attachment, MakeBatch(0, 200), kNow).ok());
    if (i % 3 == 0) {
      registry.Sweep(kNow + absl::Minutes(2));  // expires it (idle past the timeout)
    } else {
      ASSERT_TRUE(registry.Close(tenant, session.session_id(), "done", kNow).ok());
    }
    if (i == 9) after_ten = SeriesCount(CollectAll(metrics, activity));
  }
  const auto families = CollectAll(metrics, activity);
  const int after_thousand = SeriesCount(families);
  // The series depend on tenants, detector kinds, states and reasons, not on sessions: ten
  // sessions make as many as a thousand, and the whole page stays under a fixed bound (2 tenants,
  // 4 detector kinds: about 180 series, histograms' buckets included).
  EXPECT_EQ(after_thousand, after_ten);
  EXPECT_LE(after_thousand, 300);
  EXPECT_EQ(Value(families, "hotfire_sessions_created_total", {{"tenant", "demo"}}) +
                Value(families, "hotfire_sessions_created_total", {{"tenant", "mascotte"}}),
            1000);
  EXPECT_EQ(Value(families, "hotfire_sessions_closed_total", {{"tenant", "demo"}, {"state", "expired"}}) +
                Value(families, "hotfire_sessions_closed_total", {{"tenant", "mascotte"}, {"state", "expired"}}),
            334);  // i % 3 == 0 for i in [0, 1000)
  EXPECT_EQ(Value(families, "hotfire_sessions_open", {{"tenant", "demo"}}), 0);
  EXPECT_EQ(Value(families, "hotfire_samples_accepted_total", {{"tenant", "demo"}}), 500 * 200);
}

}  // namespace
}  // namespace hotfire::metrics
