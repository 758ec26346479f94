// SampleStreamer's resume under the scenarios of tests/data/resume_scenarios.json, which the
// Python client's test (tests/python_client/test_resume.py) runs too: the whole reference run
// streamed to a real hotfired through a proxy that breaks the connection where the scenario
// says (counting gRPC messages in the HTTP/2 DATA frames), then checked against the offline
// engine: every sample's outputs once, in order, bit for bit; every event once, ids 1..N; the
// episodes of `hotfire detect`.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include "absl/synchronization/mutex.h"
#include "hotfire/client/episodes_from_events.h"
#include "hotfire/client/recording_batcher.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/client/session_client.h"
#include "hotfire/formats/outputs_proto.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/formats/run_config_proto.h"
#include "hotfire/run_monitor.h"
#include "support/command_result.h"
#include "support/example_tokens.h"
#include "support/loopback_hotfired.h"
#include "support/loopback_proxy.h"

namespace hotfire::client {
namespace {

namespace fs = std::filesystem;
const std::string kSource = HOTFIRE_SOURCE_DIR;

using hotfire::testing::ReadFile;

std::string DemoWriterToken() { return hotfire::testing::ExampleToken("demo", "writer"); }

// ---------------------------------------------------------------------------------------------
// The scenarios file.

struct Cut {
  bool client_side = true;  // "client" or "server"
  int64_t message = 0;      // 1-based, per connection
  bool at_middle = false;   // "middle" or "end"
};

struct ConnectionRule {
  int64_t hold_server_after = 0;  // 0: never hold
  std::optional<Cut> cut;
};

struct Scenario {
  std::string name;
  int64_t batch_samples = 0;
  int64_t max_unacked_samples = 0;  // the file's default unless the scenario sets it
  std::vector<ConnectionRule> connections;
  bool expect_replayed_outputs = false;
  bool expect_replayed_events = false;
};

// gtest prints a parameter with this (by name) instead of its bytes.
void PrintTo(const Scenario& scenario, std::ostream* os) { *os << scenario.name; }

std::vector<Scenario> LoadScenarios() {
  google::protobuf::Struct file;
  const std::string text = ReadFile(kSource + "/tests/data/resume_scenarios.json");
  if (!google::protobuf::util::JsonStringToMessage(text, &file).ok()) return {};
  std::vector<Scenario> scenarios;
  const int64_t default_unacked = static_cast<int64_t>(file.fields().at("max_unacked_samples").number_value());
  for (const google::protobuf::Value& v : file.fields().at("scenarios").list_value().values()) {
    const auto& f = v.struct_value().fields();
    Scenario s;
    s.name = f.at("name").string_value();
    s.max_unacked_samples = default_unacked;
    s.batch_samples = static_cast<int64_t>(f.at("batch_samples").number_value());
    if (f.contains("max_unacked_samples")) {
      s.max_unacked_samples = static_cast<int64_t>(f.at("max_unacked_samples").number_value());
    }
    for (const google::protobuf::Value& c : f.at("connections").list_value().values()) {
      const auto& cf = c.struct_value().fields();
      ConnectionRule rule;
      if (cf.contains("hold_server_after")) {
        rule.hold_server_after = static_cast<int64_t>(cf.at("hold_server_after").number_value());
      }
      if (cf.contains("cut")) {
        const auto& cut = cf.at("cut").struct_value().fields();
        rule.cut = Cut{cut.at("side").string_value() == "client",
                       static_cast<int64_t>(cut.at("message").number_value()),
                       cut.at("at").string_value() == "middle"};
      }
      s.connections.push_back(rule);
    }
    if (f.contains("expect")) {
      const auto& e = f.at("expect").struct_value().fields();
      s.expect_replayed_outputs = e.contains("replayed_outputs") && e.at("replayed_outputs").bool_value();
      s.expect_replayed_events = e.contains("replayed_events") && e.at("replayed_events").bool_value();
    }
    scenarios.push_back(std::move(s));
  }
  return scenarios;
}

// ---------------------------------------------------------------------------------------------
// The cutting proxy (the same rules as tests/python_client/cutting_proxy.py).

constexpr char kPreface[] = "PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";

// Counts the gRPC messages (5-byte prefix, then the body) carried by the DATA frames of one
// direction of an HTTP/2 connection, and reports where each reaches its middle and its end.
class MessageCounter {
 public:
  struct Point {
    size_t offset;  // bytes of the chunk up to and including the point
    int64_t message;
    bool middle;
  };
  explicit MessageCounter(bool client) : preface_(client ? sizeof kPreface - 1 : 0) {}

  std::vector<Point> Feed(const unsigned char* data, size_t n) {
    std::vector<Point> points;
    size_t i = 0;
    while (i < n) {
      if (preface_ > 0) {
        const size_t take = std::min(preface_, n - i);
        preface_ -= take;
        i += take;
      } else if (payload_ == 0) {
        while (header_.size() < 9 && i < n) header_.push_back(data[i++]);
        if (header_.size() == 9) {
          payload_ = (size_t{header_[0]} << 16) | (size_t{header_[1]} << 8) | header_[2];
          is_data_ = header_[3] == 0;
          pad_pending_ = is_data_ && (header_[4] & 0x8) != 0 && payload_ > 0;
          padding_ = 0;
          header_.clear();
        }
      } else if (!is_data_) {
        const size_t take = std::min(payload_, n - i);
        payload_ -= take;
        i += take;
      } else if (pad_pending_) {
        padding_ = data[i++];
        pad_pending_ = false;
        --payload_;
      } else if (payload_ == padding_) {
        const size_t take = std::min(payload_, n - i);
        payload_ -= take;
        padding_ -= take;
        i += take;
      } else {
        const size_t avail = std::min(payload_ - padding_, n - i);
        if (body_ == 0 && prefix_.size() < 5) {
          const size_t take = std::min(5 - prefix_.size(), avail);
          prefix_.insert(prefix_.end(), data + i, data + i + take);
          i += take;
          payload_ -= take;
          if (prefix_.size() == 5) {
            body_len_ = (size_t{prefix_[1]} << 24) | (size_t{prefix_[2]} << 16) | (size_t{prefix_[3]} << 8) |
                        prefix_[4];
            body_ = body_len_;
            ++messages_;
            if (body_len_ == 0) {
              prefix_.clear();
              points.push_back({i, messages_, true});
              points.push_back({i, messages_, false});
            }
          }
          continue;
        }
        const size_t take = std::min(body_, avail);
        const int64_t middle_left =
            static_cast<int64_t>(body_) - static_cast<int64_t>(body_len_ - body_len_ / 2);
        if (middle_left > 0 && static_cast<size_t>(middle_left) <= take) {
          points.push_back({i + static_cast<size_t>(middle_left), messages_, true});
        }
        body_ -= take;
        payload_ -= take;
        i += take;
        if (body_ == 0) {
          prefix_.clear();
          points.push_back({i, messages_, false});
        }
      }
    }
    return points;
  }

 private:
  size_t preface_;
  std::vector<unsigned char> header_;
  size_t payload_ = 0;
  bool is_data_ = false;
  bool pad_pending_ = false;
  size_t padding_ = 0;
  std::vector<unsigned char> prefix_;
  size_t body_ = 0;
  size_t body_len_ = 0;
  int64_t messages_ = 0;
};

// A proxy applying rules[k] to the k-th connection it accepts (connections past the rules are
// left alone): hold the server's bytes from the end of its m-th message on, or cut at the end
// or middle of the n-th message of one side.
class ScenarioCuts {
 public:
  explicit ScenarioCuts(std::vector<ConnectionRule> rules) : rules_(std::move(rules)) {}

  hotfire::testing::LoopbackProxy::RelayFactory Relays() const {
    return [this](size_t connection) {
      return std::make_unique<Relay>(connection < rules_.size() ? rules_[connection] : ConnectionRule{});
    };
  }

 private:
  class Relay final : public hotfire::testing::LoopbackProxy::Relay {
   public:
    explicit Relay(ConnectionRule rule) : rule_(std::move(rule)) {}

    hotfire::testing::LoopbackProxy::Verdict OnBytes(bool from_server, const unsigned char* data, size_t n) override {
      const int side = from_server ? 1 : 0;
      size_t forward = n;
      std::optional<size_t> hold_from;
      bool cut_here = false;
      for (const MessageCounter::Point& p : counters_[side].Feed(data, n)) {
        if (from_server && rule_.hold_server_after > 0 && !held_ && !hold_from && !p.middle &&
            p.message == rule_.hold_server_after) {
          hold_from = p.offset;
        }
        if (rule_.cut && rule_.cut->client_side == !from_server && rule_.cut->message == p.message &&
            rule_.cut->at_middle == p.middle) {
          forward = p.offset;
          cut_here = true;
          break;
        }
      }
      if (from_server && held_) {
        forward = 0;
      } else if (hold_from) {
        forward = std::min(forward, *hold_from);
        held_ = true;
      }
      return {forward, cut_here};
    }

   private:
    const ConnectionRule rule_;
    MessageCounter counters_[2] = {MessageCounter(true), MessageCounter(false)};
    bool held_ = false;
  };

  const std::vector<ConnectionRule> rules_;
};

// ---------------------------------------------------------------------------------------------

// Everything a stream delivers, in order.
class CollectingHandler final : public StreamHandler {
 public:
  explicit CollectingHandler(int detectors) : detectors_(detectors) {}
  void OnAttached(const v1::Attached& attached) override {
    absl::MutexLock lock(&mu_);
    attached_.push_back(attached);
  }
  void OnOutputs(const v1::Outputs& outputs) override {
    absl::MutexLock lock(&mu_);
    for (int i = 0; i < outputs.t_ns_size(); ++i) sequences_.push_back(outputs.first_sequence() + i);
    t_ns_.insert(t_ns_.end(), outputs.t_ns().begin(), outputs.t_ns().end());
    absl::StatusOr<std::vector<DetectorOutput>> rows = formats::OutputsFromProto(outputs, detectors_);
    if (!rows.ok()) {
      ++bad_messages_;
      return;
    }
    rows_.insert(rows_.end(), rows->begin(), rows->end());
  }
  void OnEvent(const v1::AlarmEvent& event) override {
    absl::MutexLock lock(&mu_);
    events_.push_back(event);
  }

  const int detectors_;
  mutable absl::Mutex mu_;
  std::vector<int64_t> sequences_;
  std::vector<int64_t> t_ns_;
  std::vector<DetectorOutput> rows_;  // row-major, detectors_ per sample
  std::vector<v1::AlarmEvent> events_;
  std::vector<v1::Attached> attached_;
  int bad_messages_ = 0;
};

bool SameBits(double a, double b) { return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b); }

// The first difference between two output rows, or "".
std::string Difference(const DetectorOutput& a, const DetectorOutput& b) {
  if (!SameBits(a.residual, b.residual)) return "residual";
  if (!SameBits(a.delta, b.delta)) return "delta";
  if (!SameBits(a.s1, b.s1)) return "s1";
  if (!SameBits(a.s2, b.s2)) return "s2";
  if (a.flag_s1 != b.flag_s1 || a.flag_s2 != b.flag_s2 || a.delta_at_floor != b.delta_at_floor) return "flags";
  if (a.state != b.state) return "state";
  if (a.input_fault != b.input_fault) return "input_fault";
  if (!SameBits(a.estimate, b.estimate)) return "estimate";
  if (!SameBits(a.nis, b.nis)) return "nis";
  if (!SameBits(a.covariance, b.covariance)) return "covariance";
  return "";
}

class ResumeScenarioTest : public ::testing::TestWithParam<Scenario> {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("hotfire_resume_" + std::to_string(::getpid())));
    fs::create_directories(*dir_);
    server_ = new hotfire::testing::LoopbackHotfired(*dir_);
    port_ = server_->port();
    auto recording = formats::ReadRecordingCsv(kSource + "/tests/data/reference_run/recording.csv");
    auto config = formats::ReadRunConfigJson(kSource + "/configs/reference_run.json");
    if (!recording.ok() || !config.ok()) return;
    recording_ = new Recording(*std::move(recording));
    config_ = new RunConfig(*std::move(config));
    // The offline truth, as `hotfire detect` computes it: every sample through RunMonitor::Step.
    absl::StatusOr<RunMonitor> monitor = RunMonitor::Create(*config_);
    if (!monitor.ok()) return;
    detectors_ = monitor->detector_count();
    offline_ = new std::vector<DetectorOutput>();
    std::vector<AlarmEvent> events;
    std::vector<double> raw(config_->channels.size());
    std::vector<DetectorOutput> row(detectors_);
    for (int64_t i = 0; i < recording_->size(); ++i) {
      for (size_t c = 0; c < raw.size(); ++c) {
        raw[c] = recording_->columns[recording_->ChannelIndex(config_->channels[c].name)][i];
      }
      monitor->Step(recording_->time_ns[i], raw, row, &events);
      offline_->insert(offline_->end(), row.begin(), row.end());
    }
    monitor->Finish(&events);
    offline_episodes_ = new std::vector<formats::AlarmEpisode>();
    for (const AlarmEvent& e : events) {
      if (e.kind != AlarmEvent::Kind::kCleared) continue;
      const Detector& d = monitor->detector(e.detector);
      offline_episodes_->push_back({d.name(), e.direction,
                                    e.direction == FlagDirection::kS1 ? d.flag_names().s1 : d.flag_names().s2,
                                    e.start_ns, e.end_ns});
    }
    std::stable_sort(offline_episodes_->begin(), offline_episodes_->end(),
                     [](const formats::AlarmEpisode& a, const formats::AlarmEpisode& b) { return a.start_ns < b.start_ns; });
  }
  static void TearDownTestSuite() {
    delete server_;  // stops it
    server_ = nullptr;
    fs::remove_all(*dir_);
    delete dir_;
    delete recording_;
    delete config_;
    delete offline_;
    delete offline_episodes_;
  }

  static fs::path* dir_;
  static hotfire::testing::LoopbackHotfired* server_;
  static int port_;
  static int detectors_;
  static Recording* recording_;
  static RunConfig* config_;
  static std::vector<DetectorOutput>* offline_;
  static std::vector<formats::AlarmEpisode>* offline_episodes_;
};

fs::path* ResumeScenarioTest::dir_ = nullptr;
hotfire::testing::LoopbackHotfired* ResumeScenarioTest::server_ = nullptr;
int ResumeScenarioTest::port_ = 0;
int ResumeScenarioTest::detectors_ = 0;
Recording* ResumeScenarioTest::recording_ = nullptr;
RunConfig* ResumeScenarioTest::config_ = nullptr;
std::vector<DetectorOutput>* ResumeScenarioTest::offline_ = nullptr;
std::vector<formats::AlarmEpisode>* ResumeScenarioTest::offline_episodes_ = nullptr;

TEST_P(ResumeScenarioTest, LosesAndDoublesNothing) {
  const Scenario& scenario = GetParam();
  ASSERT_GT(port_, 0) << server_->log();
  ASSERT_NE(offline_, nullptr);

  // Unary calls go direct; only the stream goes through the proxy.
  ConnectionOptions direct;
  direct.target = "127.0.0.1:" + std::to_string(port_);
  direct.token = DemoWriterToken();
  absl::StatusOr<SessionClient> client = SessionClient::Connect(direct);
  ASSERT_TRUE(client.ok()) << client.status();
  v1::CreateSessionRequest request;
  request.set_run_id("cc_resume_" + scenario.name);
  *request.mutable_config() = formats::RunConfigToProto(*config_);
  request.mutable_config()->set_run_id(request.run_id());
  absl::StatusOr<v1::CreateSessionResponse> created = client->CreateSession(request);
  ASSERT_TRUE(created.ok()) << created.status();
  const std::string session = created->session().session_id();

  CollectingHandler handler(detectors_);
  StreamerStats stats;
  int cuts = 0;
  {
    const ScenarioCuts policy(scenario.connections);
    hotfire::testing::LoopbackProxy proxy(port_, policy.Relays());
    ConnectionOptions proxied = direct;
    proxied.target = "127.0.0.1:" + std::to_string(proxy.port());
    absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = MakeChannel(proxied);
    ASSERT_TRUE(channel.ok()) << channel.status();
    StreamerOptions options;
    options.max_unacked_samples = scenario.max_unacked_samples;
    options.backoff.give_up_after = absl::Seconds(120);
    auto streamer = SampleStreamer::Start(*channel, proxied, session, &handler, options);
    ASSERT_TRUE(streamer.ok()) << streamer.status();
    absl::StatusOr<RecordingBatcher> batcher = RecordingBatcher::Create(*recording_, *config_, scenario.batch_samples);
    ASSERT_TRUE(batcher.ok()) << batcher.status();
    for (int64_t b = 0; b < batcher->batch_count(); ++b) {
      ASSERT_TRUE((*streamer)->Send(batcher->Batch(b)).ok()) << "batch " << b;
    }
    const absl::Status finished = (*streamer)->Finish();
    ASSERT_TRUE(finished.ok()) << finished;
    stats = (*streamer)->stats();
    cuts = proxy.cuts();
  }
  absl::StatusOr<v1::RunSummary> closed = client->CloseSession(session, "resume scenario done");
  ASSERT_TRUE(closed.ok()) << closed.status();

  EXPECT_EQ(cuts, static_cast<int>(scenario.connections.size()));
  EXPECT_EQ(stats.attaches, static_cast<int64_t>(scenario.connections.size()) + 1);

  absl::MutexLock lock(&handler.mu_);
  bool replayed_outputs = false, replayed_events = false;
  for (const v1::Attached& a : handler.attached_) {
    replayed_outputs |= a.resumed() && a.replayed_outputs_from() < a.next_sequence();
    replayed_events |= a.resumed() && a.replayed_events() > 0;
  }
  if (scenario.expect_replayed_outputs) {
    EXPECT_TRUE(replayed_outputs) << "no re-attach was owed outputs";
  }
  if (scenario.expect_replayed_events) {
    EXPECT_TRUE(replayed_events) << "no re-attach was owed events";
  }
  const int64_t n = recording_->size();
  EXPECT_EQ(handler.bad_messages_, 0);
  ASSERT_EQ(static_cast<int64_t>(handler.sequences_.size()), n);
  for (int64_t i = 0; i < n; ++i) {
    ASSERT_EQ(handler.sequences_[i], i) << "outputs out of order or doubled";
    ASSERT_EQ(handler.t_ns_[i], recording_->time_ns[i]);
  }
  for (int64_t k = 0; k < n * detectors_; ++k) {
    ASSERT_EQ(Difference(handler.rows_[k], (*offline_)[k]), "")
        << "sample " << k / detectors_ << ", detector " << k % detectors_;
  }
  // Events: those streamed are the first of the run's, once each, ids from 1.
  const auto& all = closed->alarms();
  for (int i = 0; i < all.size(); ++i) EXPECT_EQ(all[i].id(), static_cast<uint64_t>(i + 1));
  ASSERT_LE(handler.events_.size(), static_cast<size_t>(all.size()));
  for (size_t i = 0; i < handler.events_.size(); ++i) EXPECT_EQ(handler.events_[i].id(), i + 1);
  const std::vector<v1::AlarmEvent> run_events(all.begin(), all.end());
  EXPECT_EQ(EpisodesFromEvents(run_events), *offline_episodes_);
  EXPECT_FALSE(offline_episodes_->empty());
  EXPECT_EQ(closed->session().counts().samples_processed(), n);
}

INSTANTIATE_TEST_SUITE_P(File, ResumeScenarioTest, ::testing::ValuesIn(LoadScenarios()),
                         [](const ::testing::TestParamInfo<Scenario>& info) { return info.param.name; });

}  // namespace
}  // namespace hotfire::client
