// client::ReplayRun against the real service in this process (TestServer): a recording's first
// 38 s streamed, closed, and compared with the offline engine on the same samples; its refusals
// and the listener's part.
#include "hotfire/client/replay_run.h"

#include <memory>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "collecting_handler.h"
#include "hotfire/formats/run_config_proto.h"
#include "test_server.h"

namespace hotfire::service::testing {
namespace {

using ::testing::HasSubstr;

// The reference run's samples [0, n) as a Recording.
Recording FirstSamples(int64_t n) {
  const Recording& all = ReferenceRun::Get().recording;
  Recording part;
  part.channel_names = all.channel_names;
  part.time_ns.assign(all.time_ns.begin(), all.time_ns.begin() + n);
  for (const std::vector<double>& column : all.columns) part.columns.emplace_back(column.begin(), column.begin() + n);
  return part;
}

RunConfig CoreConfig() {
  absl::StatusOr<RunConfig> config = formats::RunConfigFromProto(ReferenceRun::Get().config);
  EXPECT_TRUE(config.ok()) << config.status();
  return *config;
}

class Listener final : public client::ReplayListener {
 public:
  explicit Listener(int detectors) : handler(detectors) {}
  absl::StatusOr<client::StreamHandler*> OnSession(const v1::CreateSessionResponse& created, int attempt) override {
    sessions.push_back(created.session());
    attempts.push_back(attempt);
    if (!refuse.ok()) return refuse;
    return &handler;
  }
  void OnProgress(int64_t sent, int64_t, int64_t total, absl::Duration) override {
    last_sent = sent;
    last_total = total;
  }
  void OnRestart(const absl::Status&, const std::string&, int, int) override { ++restarts; }

  CollectingHandler handler;
  absl::Status refuse;
  std::vector<v1::Session> sessions;
  std::vector<int> attempts;
  int64_t last_sent = 0, last_total = 0;
  int restarts = 0;
};

client::SessionClient ClientOf(const TestServer& server) {
  client::ConnectionOptions connection;
  connection.target = absl::StrCat("127.0.0.1:", server.port());
  connection.token = kWriterToken;
  absl::StatusOr<client::SessionClient> client = client::SessionClient::Connect(connection);
  EXPECT_TRUE(client.ok()) << client.status();
  return *std::move(client);
}

client::ReplayRunOptions Options(const std::string& run_id, bool close = true) {
  client::ReplayRunOptions options;
  options.run_id = run_id;
  options.config = CoreConfig();
  options.speed = 0;
  options.close = close;
  return options;
}

// 38 s: p_out_cusum's first episode (from 37.363 s) is still open at the end; the close ends it.
constexpr int64_t kSamples = 38'000;

TEST(ReplayRunTest, StreamsTheRecordingAndDeliversTheOfflineOutputsAndEveryEventOnce) {
  TestServer server;
  const client::SessionClient client = ClientOf(server);
  const Recording recording = FirstSamples(kSamples);
  absl::StatusOr<client::RecordingBatcher> batcher = client::RecordingBatcher::Create(recording, CoreConfig(), 500);
  ASSERT_TRUE(batcher.ok());
  absl::StatusOr<client::ReplayRun> run = client::ReplayRun::Create(client, &*batcher, Options("replay-run-1"));
  ASSERT_TRUE(run.ok()) << run.status();
  absl::StatusOr<v1::ServerInfo> info = client.GetServerInfo();
  ASSERT_TRUE(info.ok());
  const ReferenceRun::Offline offline = ReferenceRun::Get().RunOffline(kSamples);
  Listener listener(offline.detectors);

  const client::ReplayResult result = run->Run(*info, &listener);
  ASSERT_TRUE(result.status.ok()) << result.call << ": " << result.status;
  EXPECT_EQ(result.restarts, 0);
  EXPECT_EQ(listener.restarts, 0);
  EXPECT_EQ(listener.attempts, std::vector<int>{0});
  EXPECT_EQ(listener.last_sent, kSamples);
  EXPECT_EQ(listener.last_total, kSamples);
  EXPECT_EQ(result.samples_sent, kSamples);
  EXPECT_EQ(result.stats.processed_through, kSamples - 1);

  // Every sample's outputs once, in order, the offline engine's bit for bit.
  const std::vector<int64_t> sequences = listener.handler.sequences();
  ASSERT_EQ(sequences.size(), static_cast<size_t>(kSamples));
  for (int64_t i = 0; i < kSamples; ++i) ASSERT_EQ(sequences[i], i);
  const std::vector<DetectorOutput> rows = listener.handler.rows();
  ASSERT_EQ(rows.size(), offline.outputs.size());
  for (size_t i = 0; i < rows.size(); ++i) ASSERT_TRUE(SameRow(rows[i], offline.outputs[i])) << "row " << i;

  // The offline events, then the close's CLEARED of the open episode: all of them, each once,
  // are the summary's.
  ASSERT_TRUE(result.summary.has_value());
  const std::vector<v1::AlarmEvent> events = listener.handler.events();
  ASSERT_EQ(events.size(), offline.events.size() + 1);
  ASSERT_EQ(result.summary->alarms_size(), static_cast<int>(events.size()));
  for (size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(events[i].id(), i + 1);
    EXPECT_EQ(events[i].id(), result.summary->alarms(static_cast<int>(i)).id());
  }
  for (size_t i = 0; i < offline.events.size(); ++i) EXPECT_EQ(events[i].start_ns(), offline.events[i].start_ns);
  EXPECT_EQ(events.back().kind(), v1::AlarmEvent::KIND_CLEARED);
  EXPECT_EQ(events.back().detector_name(), "p_out_cusum");
  EXPECT_EQ(events.back().start_ns(), 37'363'000'000);
  EXPECT_EQ(result.summary->session().state(), v1::SESSION_STATE_CLOSED);
}

TEST(ReplayRunTest, ARunIdWhoseSessionHoldsSamplesIsRefusedBeforeStreaming) {
  TestServer server;
  const client::SessionClient client = ClientOf(server);
  const Recording recording = FirstSamples(1'000);
  absl::StatusOr<client::RecordingBatcher> batcher = client::RecordingBatcher::Create(recording, CoreConfig(), 100);
  ASSERT_TRUE(batcher.ok());
  absl::StatusOr<v1::ServerInfo> info = client.GetServerInfo();
  ASSERT_TRUE(info.ok());
  absl::StatusOr<client::ReplayRun> open = client::ReplayRun::Create(client, &*batcher, Options("twice", false));
  ASSERT_TRUE(open.ok());
  Listener first(4);
  ASSERT_TRUE(open->Run(*info, &first).status.ok());

  Listener second(4);
  const client::ReplayResult again = open->Run(*info, &second);
  EXPECT_EQ(again.status.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(again.call, "") << "a local refusal: its message says all";
  EXPECT_THAT(again.status.message(),
              HasSubstr("run 'twice' already has session " + first.sessions[0].session_id() + " with 1000 samples"));
  EXPECT_TRUE(second.sessions.empty()) << "no handler asked for";
  EXPECT_EQ(again.samples_sent, 0);
}

TEST(ReplayRunTest, AListenerThatCannotTakeTheSessionStopsTheRunBeforeAnySample) {
  TestServer server;
  const client::SessionClient client = ClientOf(server);
  const Recording recording = FirstSamples(1'000);
  absl::StatusOr<client::RecordingBatcher> batcher = client::RecordingBatcher::Create(recording, CoreConfig(), 100);
  ASSERT_TRUE(batcher.ok());
  absl::StatusOr<v1::ServerInfo> info = client.GetServerInfo();
  ASSERT_TRUE(info.ok());
  absl::StatusOr<client::ReplayRun> run = client::ReplayRun::Create(client, &*batcher, Options("no-file"));
  ASSERT_TRUE(run.ok());
  Listener listener(4);
  listener.refuse = absl::InternalError("cannot open out/outputs.csv");
  const client::ReplayResult result = run->Run(*info, &listener);
  EXPECT_EQ(result.status, listener.refuse);
  EXPECT_EQ(result.call, "");
  absl::StatusOr<v1::Session> session = client.GetSession(listener.sessions.at(0).session_id());
  ASSERT_TRUE(session.ok());
  EXPECT_EQ(session->next_sequence(), 0);
}

TEST(ReplayRunTest, BadOptionsAreInvalidArgumentsNamingTheOption) {
  const Recording recording = FirstSamples(10);
  absl::StatusOr<client::RecordingBatcher> batcher = client::RecordingBatcher::Create(recording, CoreConfig(), 5);
  ASSERT_TRUE(batcher.ok());
  absl::StatusOr<client::SessionClient> connected = client::SessionClient::Connect(client::ConnectionOptions{});
  ASSERT_TRUE(connected.ok());  // a channel only: nothing connects
  const client::SessionClient& client = *connected;
  struct Case {
    void (*change)(client::ReplayRunOptions&);
    std::string message;
  };
  const std::vector<Case> cases = {
      {[](client::ReplayRunOptions& o) { o.run_id.clear(); }, "run_id: must not be empty"},
      {[](client::ReplayRunOptions& o) { o.speed = -1; }, "speed: must be >= 0 (0: as fast as possible), got -1"},
      {[](client::ReplayRunOptions& o) { o.max_unacked_samples = 0; }, "max_unacked_samples: must be >= 1, got 0"},
      {[](client::ReplayRunOptions& o) { o.max_restarts = 101; }, "max_restarts: must be in [0, 100], got 101"},
      {[](client::ReplayRunOptions& o) { o.give_up_after = absl::Seconds(-1); }, "give_up_after: must be >= 0, got -1s"},
  };
  for (const Case& c : cases) {
    client::ReplayRunOptions options = Options("bad");
    c.change(options);
    const absl::StatusOr<client::ReplayRun> run = client::ReplayRun::Create(client, &*batcher, options);
    EXPECT_EQ(run.status().code(), absl::StatusCode::kInvalidArgument) << c.message;
    EXPECT_EQ(run.status().message(), c.message);
  }
}

}  // namespace
}  // namespace hotfire::service::testing
