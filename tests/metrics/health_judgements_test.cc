// The pure parts of hotfire::metrics: the NIS window and its chi-square bounds, the stalled and
// off-rate judgements, /proc parsing, gRPC labels and the RPC series. Expected values by hand or from an
// independent tool (scipy.stats.chi2.ppf, quoted where used).
#include <cmath>
#include <deque>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hotfire/metrics/grpc_metrics_interceptor.h"
#include "hotfire/metrics/nis_window.h"
#include "hotfire/metrics/process_collector.h"
#include "hotfire/metrics/service_metrics.h"
#include "hotfire/metrics/stream_activity_collector.h"

namespace hotfire::metrics {
namespace {

struct BoundsCase {
  int64_t samples;
  double probability;
  double lower, upper;  // scipy.stats.chi2.ppf((1 -+ p) / 2, N) / N
};

class ChiSquareBoundsTest : public ::testing::TestWithParam<BoundsCase> {};

TEST_P(ChiSquareBoundsTest, MatchTheExactQuantilesWithinAPartPerThousand) {
  const BoundsCase c = GetParam();
  const NisBounds bounds = ChiSquareMeanBounds(c.samples, c.probability);
  EXPECT_NEAR(bounds.lower, c.lower, 1e-3 * c.lower);
  EXPECT_NEAR(bounds.upper, c.upper, 1e-3 * c.upper);
}

INSTANTIATE_TEST_SUITE_P(Quantiles, ChiSquareBoundsTest,
                         ::testing::Values(BoundsCase{1000, 0.999, 0.8593615055806303, 1.153737850064835},
                                           BoundsCase{100, 0.99, 0.6732756330547918, 1.401694894423138}));

TEST(NisWindowTest, MeanIsOverTheNewestBatchesMakingTheWindow) {
  NisWindow window(100, 0.999, 1);
  std::deque<std::pair<double, int64_t>> kept;  // the naive reference
  std::mt19937 random(7);
  for (int b = 0; b < 200; ++b) {
    const int64_t count = 1 + static_cast<int64_t>(random() % 40);
    const double sum = static_cast<double>(count) * (0.5 + (random() % 100) / 50.0);
    window.Add(sum, count);
    kept.emplace_back(sum, count);
    int64_t total = 0;
    for (const auto& k : kept) total += k.second;
    while (total - kept.front().second >= 100) {
      total -= kept.front().second;
      kept.pop_front();
    }
    double s = 0;
    for (const auto& k : kept) s += k.first;
    ASSERT_EQ(window.samples(), total);
    ASSERT_NEAR(window.mean(), s / static_cast<double>(total), 1e-9);
  }
}

TEST(NisWindowTest, VerdictNeedsAFullWindowThenComparesWithTheWidenedBounds) {
  NisWindow window(1000, 0.999, 10);
  EXPECT_NEAR(window.bounds().upper, 11.53737850064835, 0.02);
  EXPECT_NEAR(window.bounds().lower, 0.08593615055806303, 2e-4);
  window.Add(500.0, 500);
  EXPECT_EQ(window.verdict(), NisWindow::Verdict::kNotEnoughSamples);
  window.Add(500.0, 500);
  EXPECT_EQ(window.verdict(), NisWindow::Verdict::kWithin);
  window.Add(12.0 * 1000, 1000);  // replaces the window: mean 12 > 11.54
  EXPECT_EQ(window.verdict(), NisWindow::Verdict::kAbove);
  window.Add(0.05 * 1000, 1000);
  EXPECT_EQ(window.verdict(), NisWindow::Verdict::kBelow);
  window.Add(0.0, 0);  // nothing monitored: unchanged
  EXPECT_EQ(window.verdict(), NisWindow::Verdict::kBelow);
}

server::Session::StreamActivity Activity(bool attached, absl::Time last, int64_t samples, int64_t first_ns,
                                         int64_t last_ns, double rate) {
  server::Session::StreamActivity a;
  a.open = true;
  a.attached = attached;
  a.last_activity = last;
  a.samples_processed = samples;
  a.first_t_ns = first_ns;
  a.last_t_ns = last_ns;
  a.declared_rate_hz = rate;
  return a;
}

TEST(StreamActivityTest, StalledOnlyWhenAttachedAndSilentPastTheThreshold) {
  const absl::Time t0 = absl::FromUnixSeconds(1000);
  EXPECT_TRUE(StreamStalled(Activity(true, t0, 0, 0, 0, 1000), t0 + absl::Seconds(11), absl::Seconds(10)));
  EXPECT_FALSE(StreamStalled(Activity(true, t0, 0, 0, 0, 1000), t0 + absl::Seconds(10), absl::Seconds(10)));
  EXPECT_FALSE(StreamStalled(Activity(false, t0, 0, 0, 0, 1000), t0 + absl::Hours(1), absl::Seconds(10)));
  server::Session::StreamActivity closed = Activity(true, t0, 0, 0, 0, 1000);
  closed.open = false;
  EXPECT_FALSE(StreamStalled(closed, t0 + absl::Hours(1), absl::Seconds(10)));
}

TEST(StreamActivityTest, RateOffComparesSamplesOverTimeWithTheDeclaredRate) {
  // 1001 samples over 1 s: 1000 Hz.
  EXPECT_FALSE(RateOff(Activity(true, {}, 1001, 0, 1'000'000'000, 1000), 0.05));
  EXPECT_FALSE(RateOff(Activity(true, {}, 1001, 0, 1'000'000'000, 1040), 0.05));  // 3.8 % off
  EXPECT_TRUE(RateOff(Activity(true, {}, 1001, 0, 1'000'000'000, 1060), 0.05));   // 5.7 % off
  EXPECT_TRUE(RateOff(Activity(true, {}, 1001, 0, 1'000'000'000, 500), 0.05));
  EXPECT_FALSE(RateOff(Activity(true, {}, 1, 0, 0, 500), 0.05));  // one sample: no rate yet
}

TEST(ProcessCollectorTest, ParsesStatWithParenthesesInTheCommandName) {
  // Fields 3.. after "(comm) ": state ppid pgrp session tty tpgid flags minflt cminflt majflt
  // cmajflt utime=250 stime=150 cutime cstime priority nice threads itrealvalue starttime=5000.
  const std::string stat =
      "4242 (hot fire) (d)) S 1 4242 4242 0 -1 4194560 100 0 0 0 250 150 0 0 20 0 8 0 5000 800000000 4000 "
      "18446744073709551615";
  const ProcessFigures f = ParseProcFiles(stat, "195000 4000 900 1 0 5000 0\n", "cpu 1 2 3\nbtime 1700000000\n",
                                          100, 4096);
  ASSERT_TRUE(f.cpu_seconds && f.start_time_seconds && f.resident_bytes && f.virtual_bytes);
  EXPECT_DOUBLE_EQ(*f.cpu_seconds, 4.0);                   // (250 + 150) / 100
  EXPECT_DOUBLE_EQ(*f.start_time_seconds, 1700000050.0);   // btime + 5000 / 100
  EXPECT_DOUBLE_EQ(*f.resident_bytes, 4000.0 * 4096);
  EXPECT_DOUBLE_EQ(*f.virtual_bytes, 195000.0 * 4096);
}

TEST(ProcessCollectorTest, ReadsThisProcess) {
  const ProcessFigures f = ReadProcessFigures();
  ASSERT_TRUE(f.open_fds && f.resident_bytes && f.cpu_seconds);
  EXPECT_GE(*f.open_fds, 3);  // stdin, stdout, stderr at least
  EXPECT_GT(*f.resident_bytes, 0);
}

std::string Name(const RpcName& n) { return n.service + "/" + n.method; }

TEST(GrpcMetricsTest, ServiceAndMethodLabelsAreBoundedToTheServedMethods) {
  EXPECT_EQ(Name(RpcNameOf("/hotfire.v1.SessionService/CreateSession")), "hotfire.v1.SessionService/CreateSession");
  EXPECT_EQ(Name(RpcNameOf("/hotfire.v1.SessionService/StreamSamples")), "hotfire.v1.SessionService/StreamSamples");
  EXPECT_EQ(Name(RpcNameOf("/hotfire.v1.SessionService/NoSuchMethod")), "other/other");
  EXPECT_EQ(Name(RpcNameOf("/grpc.health.v1.Health/Check")), "grpc.health.v1.Health/Check");
  EXPECT_EQ(Name(RpcNameOf("/grpc.health.v1.Health/Watch")), "grpc.health.v1.Health/Watch");
  EXPECT_EQ(Name(RpcNameOf("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo")),
            "grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo");
  EXPECT_EQ(Name(RpcNameOf("/grpc.reflection.v1alpha.ServerReflection/Other")), "other/other");
  EXPECT_EQ(Name(RpcNameOf("/random.Service/anything-a-client-sends")), "other/other");
  EXPECT_EQ(Name(RpcNameOf("")), "other/other");
}

TEST(GrpcMetricsTest, TypeAndCodeLabelsAreGoGrpcPrometheusNames) {
  using Type = grpc::experimental::ServerRpcInfo::Type;
  EXPECT_EQ(RpcTypeLabel(Type::UNARY), "unary");
  EXPECT_EQ(RpcTypeLabel(Type::CLIENT_STREAMING), "client_stream");
  EXPECT_EQ(RpcTypeLabel(Type::SERVER_STREAMING), "server_stream");
  EXPECT_EQ(RpcTypeLabel(Type::BIDI_STREAMING), "bidi_stream");
  EXPECT_EQ(RpcCodeLabel(0), "OK");
  EXPECT_EQ(RpcCodeLabel(10), "ABORTED");
  EXPECT_EQ(RpcCodeLabel(14), "UNAVAILABLE");
  EXPECT_EQ(RpcCodeLabel(16), "UNAUTHENTICATED");
  EXPECT_EQ(RpcCodeLabel(17), "UNKNOWN");
  EXPECT_EQ(RpcCodeLabel(-1), "UNKNOWN");
}

const prometheus::ClientMetric* Find(const std::vector<prometheus::MetricFamily>& families, const std::string& name,
                                     const std::map<std::string, std::string>& labels) {
  for (const prometheus::MetricFamily& family : families) {
    if (family.name != name) continue;
    for (const prometheus::ClientMetric& metric : family.metric) {
      std::map<std::string, std::string> have;
      for (const auto& label : metric.label) have[label.name] = label.value;
      if (have == labels) return &metric;
    }
  }
  return nullptr;
}

// The three series stock dashboards read, with go-grpc-prometheus's label names: started at the
// start, handled by code at the end, and the time between in the histogram.
TEST(GrpcMetricsTest, RpcsAreCountedAndTimedUnderTheStockGrpcNames) {
  ServiceMetrics metrics;
  const RpcLabels create{"hotfire.v1.SessionService", "CreateSession", "unary"};
  const RpcLabels stream{"hotfire.v1.SessionService", "StreamSamples", "bidi_stream"};
  metrics.CountRpcStarted(create);
  metrics.CountRpcStarted(create);
  metrics.CountRpcStarted(create);
  metrics.CountRpcStarted(stream);
  metrics.CountRpcHandled(create, "OK", 0.004);
  metrics.CountRpcHandled(create, "INVALID_ARGUMENT", 0.02);
  metrics.CountRpcHandled(stream, "ABORTED", 120.0);
  const std::vector<prometheus::MetricFamily> families = metrics.registry()->Collect();
  const std::map<std::string, std::string> create_labels = {
      {"grpc_service", "hotfire.v1.SessionService"}, {"grpc_method", "CreateSession"}, {"grpc_type", "unary"}};
  const std::map<std::string, std::string> stream_labels = {
      {"grpc_service", "hotfire.v1.SessionService"}, {"grpc_method", "StreamSamples"}, {"grpc_type", "bidi_stream"}};

  const prometheus::ClientMetric* started = Find(families, "grpc_server_started_total", create_labels);
  ASSERT_NE(started, nullptr);
  EXPECT_EQ(started->counter.value, 3);  // one still running: started, not handled
  auto with_code = [](std::map<std::string, std::string> labels, const std::string& code) {
    labels["grpc_code"] = code;
    return labels;
  };
  const prometheus::ClientMetric* ok = Find(families, "grpc_server_handled_total", with_code(create_labels, "OK"));
  const prometheus::ClientMetric* bad =
      Find(families, "grpc_server_handled_total", with_code(create_labels, "INVALID_ARGUMENT"));
  const prometheus::ClientMetric* aborted =
      Find(families, "grpc_server_handled_total", with_code(stream_labels, "ABORTED"));
  ASSERT_TRUE(ok != nullptr && bad != nullptr && aborted != nullptr);
  EXPECT_EQ(ok->counter.value, 1);
  EXPECT_EQ(bad->counter.value, 1);
  EXPECT_EQ(aborted->counter.value, 1);

  const prometheus::ClientMetric* seconds = Find(families, "grpc_server_handling_seconds", create_labels);
  ASSERT_NE(seconds, nullptr);
  EXPECT_EQ(seconds->histogram.sample_count, 2u);
  EXPECT_DOUBLE_EQ(seconds->histogram.sample_sum, 0.024);
  // Cumulative buckets: 0.004 <= 0.005; 0.02 <= 0.025; both <= 10.
  std::map<double, uint64_t> buckets;
  for (const auto& b : seconds->histogram.bucket) buckets[b.upper_bound] = b.cumulative_count;
  EXPECT_EQ(buckets.at(0.005), 1u);
  EXPECT_EQ(buckets.at(0.01), 1u);
  EXPECT_EQ(buckets.at(0.025), 2u);
  EXPECT_EQ(buckets.at(10), 2u);
  const prometheus::ClientMetric* stream_seconds = Find(families, "grpc_server_handling_seconds", stream_labels);
  ASSERT_NE(stream_seconds, nullptr);
  std::map<double, uint64_t> stream_buckets;
  for (const auto& b : stream_seconds->histogram.bucket) stream_buckets[b.upper_bound] = b.cumulative_count;
  EXPECT_EQ(stream_buckets.at(60), 0u);  // a two-minute stream lands in the minutes buckets
  EXPECT_EQ(stream_buckets.at(300), 1u);
}

}  // namespace
}  // namespace hotfire::metrics
