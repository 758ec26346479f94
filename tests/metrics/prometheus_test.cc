// End to end against a real Prometheus server: hotfired (this build) with its /metrics endpoint
// on a loopback port, Debian's /usr/bin/prometheus scraping it every second, the real `hotfire`
// program replaying the recorded reference run. The counts Prometheus holds must equal what the
// replays sent and what the service raised (`hotfire detect`'s episodes, the recording's rows),
// and a stalled stream, an off-rate session and a diverging filter (b = a^2/V of Eq. 6 a hundred
// times too large) must show in the series the docs name. The Grafana dashboard's queries are run
// against the same server: its query API refuses an expression that does not parse.
//
// Tenants: "demo" gets the healthy runs, "mascotte" the faulty ones, so each figure has one
// source.
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../service/process_child.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"
#include "http_get.h"

namespace {

namespace fs = std::filesystem;
using hotfire::metrics::testing::FreePort;
using hotfire::metrics::testing::HttpGet;
using hotfire::metrics::testing::UrlEncode;
using hotfire::service::testing::ChildProcess;
using hotfire::service::testing::ReadWholeFile;
using hotfire::service::testing::RunProcess;

const std::string kSource = HOTFIRE_SOURCE_DIR;
const std::string kRecording = kSource + "/tests/data/reference_run/recording.csv";
const std::string kConfig = kSource + "/configs/reference_run.json";
const std::string kTenants = kSource + "/deploy/tenants.example.json";
const std::string kTokens = kSource + "/deploy/tenants.example.tokens.txt";
const std::string kPrometheus = "/usr/bin/prometheus";

std::string TokenOf(const std::string& tenant, const std::string& role) {
  std::istringstream lines(ReadWholeFile(kTokens));
  std::string t, r, token;
  while (lines >> t >> r >> token) {
    if (t == tenant && r == role) return token;
  }
  return "";
}

int CountLines(const std::string& path) {
  std::ifstream in(path);
  int lines = 0;
  for (std::string line; std::getline(in, line);) lines += !line.empty();
  return lines;
}

int ReadPort(const fs::path& file) {
  std::ifstream in(file);
  int port = 0;
  return in >> port ? port : 0;
}

class PrometheusTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { env_ = new Environment(); }
  static void TearDownTestSuite() {
    delete env_;
    env_ = nullptr;
  }

  struct Environment {
    fs::path dir;
    std::unique_ptr<ChildProcess> hotfired;
    std::unique_ptr<ChildProcess> prometheus;
    std::unique_ptr<ChildProcess> stalled_replay;  // still streaming (slowly) while the tests query
    int metrics_port = 0;
    int grpc_port = 0;
    int prometheus_port = 0;
    int recording_samples = 0;
    int detect_episodes = -1;
    std::string error;  // set when the set-up failed

    Environment() {
      dir = fs::temp_directory_path() / ("hotfire_prometheus_" + std::to_string(::getpid()));
      fs::remove_all(dir);
      fs::create_directories(dir);
      error = Start();
    }
    ~Environment() {
      for (auto* child : {&stalled_replay, &prometheus, &hotfired}) {
        if (*child == nullptr) continue;
        (*child)->Signal(SIGTERM);
        (*child)->Wait(absl::Seconds(20));  // the destructor kills what is left
        child->reset();
      }
      fs::remove_all(dir);
    }

    std::string Start() {
      if (!fs::exists(kPrometheus)) return "no " + kPrometheus + " (apt-get install prometheus)";
      recording_samples = CountLines(kRecording) - 1;
      // The offline truth.
      const auto detect = RunProcess({HOTFIRE_CLI_PATH, "detect", "--quiet", "--recording", kRecording, "--config",
                                      kConfig, "--out_dir", (dir / "detect").string()},
                                     (dir / "detect.out").string(), (dir / "detect.err").string());
      if (detect.exit_code != 0) return "hotfire detect failed: " + ReadWholeFile((dir / "detect.err").string());
      detect_episodes = CountLines((dir / "detect" / "episodes.csv").string()) - 1;

      auto started = ChildProcess::Start(
          {HOTFIRE_HOTFIRED_PATH, "--listen=127.0.0.1:0", "--port_file=" + (dir / "grpc.port").string(),
           "--metrics_listen=127.0.0.1:0", "--metrics_port_file=" + (dir / "metrics.port").string(),
           "--metrics_stall_after_s=2", "--tenants=" + kTenants, "--drain_timeout_s=1"},
          (dir / "hotfired.out").string(), (dir / "hotfired.log").string());
      if (!started.ok()) return std::string(started.status().message());
      hotfired = *std::move(started);
      for (int i = 0; i < 600 && (grpc_port == 0 || metrics_port == 0) && hotfired->running(); ++i) {
        absl::SleepFor(absl::Milliseconds(100));
        grpc_port = ReadPort(dir / "grpc.port");
        metrics_port = ReadPort(dir / "metrics.port");
      }
      if (grpc_port == 0 || metrics_port == 0) return "hotfired did not start: " + ReadWholeFile((dir / "hotfired.log").string());

      prometheus_port = FreePort();
      std::ofstream(dir / "prometheus.yml") << "global:\n  scrape_interval: 1s\n  evaluation_interval: 1s\n"
                                            << "rule_files:\n  - " << kSource << "/deploy/prometheus/hotfire_rules.yml\n"
                                            << "scrape_configs:\n  - job_name: hotfired\n    static_configs:\n"
                                            << "      - targets: ['127.0.0.1:" << metrics_port << "']\n";
      started = ChildProcess::Start({kPrometheus, "--config.file=" + (dir / "prometheus.yml").string(),
                                     "--storage.tsdb.path=" + (dir / "tsdb").string(),
                                     absl::StrCat("--web.listen-address=127.0.0.1:", prometheus_port)},
                                    "", (dir / "prometheus.log").string());
      if (!started.ok()) return std::string(started.status().message());
      prometheus = *std::move(started);
      bool ready = false;
      for (int i = 0; i < 600 && !ready && prometheus->running(); ++i) {
        absl::SleepFor(absl::Milliseconds(100));
        ready = HttpGet(prometheus_port, "/-/ready").ok();
      }
      if (!ready) return "prometheus did not start: " + ReadWholeFile((dir / "prometheus.log").string());

      std::ofstream(dir / "demo.token") << TokenOf("demo", "writer") << "\n";
      std::ofstream(dir / "mascotte.token") << TokenOf("mascotte", "writer") << "\n";
      // A configuration whose filter diverges (b a hundred times too large), and one that declares
      // 500 Hz for the 1 kHz recording.
      const std::string config = ReadWholeFile(kConfig);
      std::ofstream(dir / "wrong_b.json") << absl::StrReplaceAll(config, {{"\"b\": 2.19e9", "\"b\": 2.19e11"}});
      std::ofstream(dir / "half_rate.json")
          << absl::StrReplaceAll(config, {{"\"sample_rate_hz\": 1000", "\"sample_rate_hz\": 500"}});

      // demo: the reference run closed, and again left open; mascotte: the wrong b, left open.
      if (std::string e = Replay("demo", "reference_closed", kConfig, {"--out_dir", (dir / "replay").string()});
          !e.empty()) {
        return e;
      }
      if (std::string e = Replay("demo", "reference_open", kConfig, {"--close=false"}); !e.empty()) return e;
      if (std::string e = Replay("mascotte", "wrong_b", (dir / "wrong_b.json").string(), {"--close=false"}); !e.empty()) {
        return e;
      }
      // mascotte: a stream that sends the recording's first 200 samples (1 kHz) in real time,
      // then waits for a sample 1000 s later: attached and silent, i.e. stalled, at a rate off
      // its declared 500 Hz.
      {
        std::ifstream in(kRecording);
        std::ofstream out(dir / "stalls.csv");
        std::string line;
        for (int i = 0; i < 201 && std::getline(in, line); ++i) out << line << "\n";
        std::getline(in, line);
        out << "1000000000000" << line.substr(line.find(',')) << "\n";
      }
      started = ChildProcess::Start(ReplayArgs("mascotte", "stalled", (dir / "half_rate.json").string(),
                                               {"--speed", "1", "--batch_samples", "100", "--recording",
                                                (dir / "stalls.csv").string()}),
                                    (dir / "stalled.out").string(), (dir / "stalled.err").string());
      if (!started.ok()) return std::string(started.status().message());
      stalled_replay = *std::move(started);
      return "";
    }

    std::vector<std::string> ReplayArgs(const std::string& tenant, const std::string& run_id,
                                        const std::string& config, const std::vector<std::string>& extra) const {
      std::vector<std::string> args = {HOTFIRE_CLI_PATH, "replay", "--progress", "never", "--recording", kRecording,
                                       "--config", config, "--run_id", run_id, "--token_file",
                                       (dir / (tenant + ".token")).string(), "--server",
                                       absl::StrCat("127.0.0.1:", grpc_port)};
      bool speed_given = false;
      for (const std::string& e : extra) speed_given = speed_given || e == "--speed";
      if (!speed_given) args.insert(args.end(), {"--speed", "0", "--batch_samples", "1000"});
      args.insert(args.end(), extra.begin(), extra.end());
      return args;
    }

    std::string Replay(const std::string& tenant, const std::string& run_id, const std::string& config,
                       const std::vector<std::string>& extra) const {
      const std::string out = (dir / (run_id + ".out")).string(), err = (dir / (run_id + ".err")).string();
      const auto result = RunProcess(ReplayArgs(tenant, run_id, config, extra), out, err, absl::Seconds(120));
      if (result.exit_code != 0) return "replay " + run_id + " failed: " + ReadWholeFile(err);
      return "";
    }
  };

  void SetUp() override { ASSERT_TRUE(env_->error.empty()) << env_->error; }

  // The value of `expr` (one series: wrap in sum() or similar), nullopt for an empty result; an
  // error for a query Prometheus refuses.
  static absl::StatusOr<std::optional<double>> Query(const std::string& expr) {
    absl::StatusOr<std::string> body = HttpGet(env_->prometheus_port, "/api/v1/query?query=" + UrlEncode(expr));
    if (!body.ok()) return body.status();
    google::protobuf::Struct answer;
    if (!google::protobuf::util::JsonStringToMessage(*body, &answer).ok()) {
      return absl::InternalError("not JSON: " + *body);
    }
    const auto& fields = answer.fields();
    if (fields.at("status").string_value() != "success") return absl::InvalidArgumentError(*body);
    const auto& result = fields.at("data").struct_value().fields().at("result").list_value();
    if (result.values_size() == 0) return std::optional<double>();
    if (result.values_size() > 1) return absl::FailedPreconditionError("more than one series: " + *body);
    const auto& value = result.values(0).struct_value().fields().at("value").list_value();
    double v = 0;
    if (!absl::SimpleAtod(value.values(1).string_value(), &v)) return absl::InternalError(*body);
    return std::optional<double>(v);
  }

  // Waits (up to 60 s: scrapes are 1 s apart) until `expr` equals `expected`; returns the last value.
  static std::optional<double> WaitFor(const std::string& expr, double expected) {
    std::optional<double> last;
    for (int i = 0; i < 600; ++i) {
      absl::StatusOr<std::optional<double>> v = Query(expr);
      EXPECT_TRUE(v.ok()) << expr << ": " << v.status();
      if (!v.ok()) return std::nullopt;
      last = *v;
      if (last.has_value() && *last == expected) return last;
      absl::SleepFor(absl::Milliseconds(100));
    }
    return last;
  }

  static Environment* env_;
};

PrometheusTest::Environment* PrometheusTest::env_ = nullptr;

TEST_F(PrometheusTest, SamplesAcceptedEqualTheRecordingRowsReplayed) {
  ASSERT_GT(env_->recording_samples, 0);
  // Two replays of the whole recording for demo.
  EXPECT_EQ(WaitFor("sum(hotfire_samples_accepted_total{tenant=\"demo\"})", 2.0 * env_->recording_samples),
            2.0 * env_->recording_samples);
  EXPECT_EQ(WaitFor("sum(hotfire_samples_rejected_total{tenant=\"demo\"}) or vector(0)", 0), 0);
}

TEST_F(PrometheusTest, AlarmsRaisedEqualTheOfflineEpisodes) {
  ASSERT_GT(env_->detect_episodes, 0);
  // The replay wrote the same episodes as `hotfire detect`, and the service counted each raise.
  EXPECT_EQ(CountLines((env_->dir / "replay" / "episodes.csv").string()) - 1, env_->detect_episodes);
  EXPECT_EQ(WaitFor("sum(hotfire_alarms_raised_total{tenant=\"demo\"})", 2.0 * env_->detect_episodes),
            2.0 * env_->detect_episodes);
}

TEST_F(PrometheusTest, SessionCountsFollowCreateAndClose) {
  EXPECT_EQ(WaitFor("sum(hotfire_sessions_created_total{tenant=\"demo\"})", 2), 2);
  EXPECT_EQ(WaitFor("sum(hotfire_sessions_closed_total{tenant=\"demo\",state=\"closed\"})", 1), 1);
  EXPECT_EQ(WaitFor("sum(hotfire_sessions_open{tenant=\"demo\"})", 1), 1);
  EXPECT_EQ(WaitFor("sum(hotfire_sessions_open{tenant=\"mascotte\"})", 2), 2);
  // CreateSession answered OK once per replay (four), as the interceptor counted, under the names
  // stock gRPC dashboards query; started as often, and timed as often.
  const std::string create = "grpc_service=\"hotfire.v1.SessionService\",grpc_method=\"CreateSession\",grpc_type=\"unary\"";
  EXPECT_EQ(WaitFor("sum(grpc_server_handled_total{" + create + ",grpc_code=\"OK\"})", 4), 4);
  EXPECT_EQ(WaitFor("sum(grpc_server_started_total{" + create + "})", 4), 4);
  EXPECT_EQ(WaitFor("sum(grpc_server_handling_seconds_count{" + create + "})", 4), 4);
  // The bench streams are bidi_stream.
  EXPECT_EQ(WaitFor("sum(grpc_server_started_total{grpc_method=\"StreamSamples\",grpc_type=\"bidi_stream\"}) >= bool 4", 1),
            1);
}

TEST_F(PrometheusTest, StalledStreamAndOffRateSessionShowForTheirTenant) {
  EXPECT_EQ(WaitFor("sum(hotfire_streams_stalled{tenant=\"mascotte\"})", 1), 1);
  EXPECT_EQ(WaitFor("sum(hotfire_sessions_off_rate{tenant=\"mascotte\"})", 1), 1);
  // demo's open session has no stream attached any more (the replay ended): not stalled; its rate
  // is the declared 1 kHz.
  EXPECT_EQ(WaitFor("sum(hotfire_streams_stalled{tenant=\"demo\"})", 0), 0);
  EXPECT_EQ(WaitFor("sum(hotfire_sessions_off_rate{tenant=\"demo\"})", 0), 0);
}

TEST_F(PrometheusTest, DivergingFilterShowsInTheNisMetricsAndTheCorrectOneDoesNot) {
  EXPECT_EQ(WaitFor("sum(hotfire_detectors_nis_out_of_bounds{tenant=\"mascotte\",bound=\"high\"})", 1), 1);
  EXPECT_EQ(WaitFor("sum(hotfire_detectors_nis_out_of_bounds{tenant=\"demo\"})", 0), 0);
  // The wrong b's windowed means are all above 10 (docs/metrics.md); the correct filter's all below.
  EXPECT_EQ(WaitFor("sum(hotfire_ekf_nis_window_mean_bucket{tenant=\"mascotte\",le=\"10\"})", 0), 0);
  const auto count = Query("sum(hotfire_ekf_nis_window_mean_count{tenant=\"demo\"})");
  ASSERT_TRUE(count.ok() && count->has_value());
  EXPECT_GT(**count, 0);
  EXPECT_EQ(WaitFor("sum(hotfire_ekf_nis_window_mean_bucket{tenant=\"demo\",le=\"10\"})", **count), **count);
}

TEST_F(PrometheusTest, AlertRulesLoadAndTheDivergenceRuleFires) {
  // The rules file the deploy ships is loaded by this server; the divergence alert goes pending
  // or firing for mascotte.
  EXPECT_EQ(WaitFor("count(ALERTS{alertname=\"HotfireDetectorDiverging\",tenant=\"mascotte\"})", 1), 1);
}

TEST_F(PrometheusTest, EveryGrafanaPanelQueryParses) {
  const std::string dashboard = ReadWholeFile(kSource + "/deploy/grafana/hotfire-dashboard.json");
  google::protobuf::Struct json;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(dashboard, &json).ok()) << "dashboard is not JSON";
  const auto& panels = json.fields().at("panels").list_value();
  ASSERT_GT(panels.values_size(), 0);
  int queries = 0;
  for (const auto& panel : panels.values()) {
    const auto& p = panel.struct_value().fields();
    if (p.at("type").string_value() == "row") continue;
    ASSERT_TRUE(p.contains("targets")) << p.at("title").string_value();
    for (const auto& target : p.at("targets").list_value().values()) {
      std::string expr = target.struct_value().fields().at("expr").string_value();
      // Grafana's variables, as Grafana would substitute them.
      expr = absl::StrReplaceAll(expr, {{"$__rate_interval", "1m"}, {"$tenant", ".*"}, {"${DS_PROMETHEUS}", ""}});
      absl::StatusOr<std::string> body =
          HttpGet(env_->prometheus_port, "/api/v1/query?query=" + UrlEncode(expr));
      EXPECT_TRUE(body.ok()) << p.at("title").string_value() << ": " << expr << ": " << body.status();
      ++queries;
    }
  }
  EXPECT_GE(queries, 10);
}

}  // namespace
