// The client library's whole runs against the real service in this process (TestServer), in one
// binary (they share the server and the collecting handler; one executable builds faster than
// two): client::ReplayRun (a recording's first 38 s streamed, closed, and compared with the
// offline engine on the same samples; its refusals and the listener's part) and client::KeptRun
// (two TestServers; the first shut down in the middle of a kept run after an acknowledgement, the
// run moving to the second: what the handler got equals the offline engine on every sample once,
// each alarm once, the acknowledgement in the second server's record; the bound; the plain mode).
#include <chrono>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "collecting_handler.h"
#include "hotfire/client/kept_run.h"
#include "hotfire/client/replay_run.h"
#include "hotfire/client/run_session.h"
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

// A TestServer, a client of it, its ServerInfo, and the first `samples` of the reference run
// batched by `batch`: what every ReplayRun test against a server starts from.
class ReplayRunTest : public ::testing::Test {
 protected:
  ReplayRunTest() : client_(ClientOf(server_)) {
    absl::StatusOr<v1::ServerInfo> info = client_.GetServerInfo();
    EXPECT_TRUE(info.ok()) << info.status();
    if (info.ok()) info_ = *std::move(info);
  }

  // The run over the first `samples` samples in batches of `batch`; the recording and the batcher
  // live as long as the test.
  absl::StatusOr<client::ReplayRun> Prepare(int64_t samples, int batch, const client::ReplayRunOptions& options) {
    recording_ = FirstSamples(samples);
    absl::StatusOr<client::RecordingBatcher> batcher = client::RecordingBatcher::Create(recording_, CoreConfig(), batch);
    if (!batcher.ok()) return batcher.status();
    batcher_.emplace(*std::move(batcher));
    return client::ReplayRun::Create(client_, &*batcher_, options);
  }

  TestServer server_;
  const client::SessionClient client_;
  v1::ServerInfo info_;
  Recording recording_;
  std::optional<client::RecordingBatcher> batcher_;
};

// 38 s: p_out_cusum's first episode (from 37.363 s) is still open at the end; the close ends it.
constexpr int64_t kSamples = 38'000;

TEST_F(ReplayRunTest, StreamsTheRecordingAndDeliversTheOfflineOutputsAndEveryEventOnce) {
  absl::StatusOr<client::ReplayRun> run = Prepare(kSamples, 500, Options("replay-run-1"));
  ASSERT_TRUE(run.ok()) << run.status();
  const ReferenceRun::Offline offline = ReferenceRun::Get().RunOffline(kSamples);
  Listener listener(offline.detectors);

  const client::ReplayResult result = run->Run(info_, &listener);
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

TEST_F(ReplayRunTest, ARunIdWhoseSessionHoldsSamplesIsRefusedBeforeStreaming) {
  absl::StatusOr<client::ReplayRun> open = Prepare(1'000, 100, Options("twice", false));
  ASSERT_TRUE(open.ok());
  Listener first(4);
  ASSERT_TRUE(open->Run(info_, &first).status.ok());

  Listener second(4);
  const client::ReplayResult again = open->Run(info_, &second);
  EXPECT_EQ(again.status.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(again.call, "") << "a local refusal: its message says all";
  EXPECT_THAT(again.status.message(),
              HasSubstr("run 'twice' already has session " + first.sessions[0].session_id() + " with 1000 samples"));
  EXPECT_TRUE(second.sessions.empty()) << "no handler asked for";
  EXPECT_EQ(again.samples_sent, 0);
}

TEST_F(ReplayRunTest, AListenerThatCannotTakeTheSessionStopsTheRunBeforeAnySample) {
  absl::StatusOr<client::ReplayRun> run = Prepare(1'000, 100, Options("no-file"));
  ASSERT_TRUE(run.ok());
  Listener listener(4);
  listener.refuse = absl::InternalError("cannot open out/outputs.csv");
  const client::ReplayResult result = run->Run(info_, &listener);
  EXPECT_EQ(result.status, listener.refuse);
  EXPECT_EQ(result.call, "");
  absl::StatusOr<v1::Session> session = client_.GetSession(listener.sessions.at(0).session_id());
  ASSERT_TRUE(session.ok());
  EXPECT_EQ(session->next_sequence(), 0);
}

TEST(ReplayRunOptionsTest, BadOptionsAreInvalidArgumentsNamingTheOption) {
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


// ---------------------------------------------------------------------------------------------
// KeptRun


std::string Address(const TestServer& server) { return absl::StrCat("127.0.0.1:", server.port()); }

// The spec of a run on `server`, and its first session created there.
struct Started {
  client::KeptRunSpec spec;
  v1::Session session;
  std::shared_ptr<grpc::Channel> channel;
};

Started CreateOn(const TestServer& server, const std::string& run_id, bool keep) {
  Started s;
  s.spec.connection.target = Address(server);
  s.spec.connection.token = kWriterToken;
  s.spec.connection.run_id = run_id;
  s.spec.run_id = run_id;
  s.spec.config = CoreConfig();
  s.spec.keep.enabled = keep;
  s.spec.keep.move_after = absl::Milliseconds(500);
  s.spec.retry.give_up_after = absl::Seconds(5);
  absl::StatusOr<client::SessionClient> client = client::SessionClient::Connect(s.spec.connection);
  EXPECT_TRUE(client.ok());
  absl::StatusOr<v1::CreateSessionResponse> created =
      client::CreateRunSession(*client, run_id, s.spec.config, v1::RunRecord(), s.spec.retry);
  EXPECT_TRUE(created.ok()) << created.status();
  s.session = created->session();
  s.channel = client->channel();
  return s;
}

template <typename Predicate>
bool WaitUntil(Predicate done) {
  for (int i = 0; i < 1000 && !done(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return done();
}

TEST(KeptRunTest, ARunWhoseServerGoesAwayMovesToTheNextOneAndDeliversEverythingOnce) {
  auto first = std::make_unique<TestServer>();
  TestServer second;
  Started run = CreateOn(*first, "kept-1", /*keep=*/true);
  run.spec.keep.other_targets = {Address(second)};
  const ReferenceRun& reference = ReferenceRun::Get();
  constexpr int64_t kSamples = 42'000, kBatch = 500;
  const ReferenceRun::Offline offline = reference.RunOffline(kSamples);
  CollectingHandler handler(offline.detectors);
  std::vector<client::RunMove> moves;
  absl::StatusOr<std::unique_ptr<client::KeptRun>> kept =
      client::KeptRun::Start(run.spec, run.channel, run.session, &handler,
                             [&](const client::RunMove& move) { moves.push_back(move); });
  ASSERT_TRUE(kept.ok()) << kept.status();

  int64_t sent = 0;
  auto send_through = [&](int64_t end) {
    for (; sent < end; sent += kBatch) {
      absl::StatusOr<int64_t> sequence = (*kept)->Send(reference.Batch(sent, sent + kBatch, 0));
      ASSERT_TRUE(sequence.ok()) << sequence.status();
      ASSERT_EQ(*sequence, sent);
    }
  };
  // Up to 38.5 s: p_out_cusum's first alarm is raised; acknowledged, and its ACKNOWLEDGED back.
  send_through(38'500);
  ASSERT_TRUE(WaitUntil([&] { return !handler.events().empty(); }));
  const v1::AlarmEvent raised = handler.events().front();
  ASSERT_EQ(raised.kind(), v1::AlarmEvent::KIND_RAISED);
  ASSERT_TRUE((*kept)->Acknowledge(raised.id(), "bob", "checked the valve").ok());
  ASSERT_TRUE(WaitUntil([&] {
    for (const v1::AlarmEvent& e : handler.events()) {
      if (e.kind() == v1::AlarmEvent::KIND_ACKNOWLEDGED) return true;
    }
    return false;
  }));
  ASSERT_TRUE(WaitUntil([&] { return (*kept)->stats().processed_through == 38'499; }));
  first.reset();  // the instance goes away with its sessions
  send_through(kSamples);
  absl::StatusOr<v1::RunSummary> summary = (*kept)->Close("done");
  ASSERT_TRUE(summary.ok()) << summary.status();

  ASSERT_EQ(moves.size(), 1u);
  EXPECT_EQ(moves[0].target, Address(second));
  EXPECT_EQ(moves[0].lost_session, run.session.session_id());
  EXPECT_EQ((*kept)->moves(), 1);
  EXPECT_EQ((*kept)->kept_bytes(), kSamples * 8 * (1 + static_cast<int64_t>(reference.recording.channel_names.size())));
  EXPECT_EQ(summary->session().next_sequence(), kSamples) << "the second session has every sample";

  // Outputs: every sample once, in order, the offline engine's.
  const std::vector<int64_t> sequences = handler.sequences();
  ASSERT_EQ(sequences.size(), static_cast<size_t>(kSamples));
  for (int64_t i = 0; i < kSamples; ++i) ASSERT_EQ(sequences[i], i);
  const std::vector<DetectorOutput> rows = handler.rows();
  ASSERT_EQ(rows.size(), offline.outputs.size());
  for (size_t i = 0; i < rows.size(); ++i) ASSERT_TRUE(SameRow(rows[i], offline.outputs[i])) << "row " << i;

  // Events: the offline engine's RAISED and CLEARED (and the close's), each once, in increasing
  // run ids, plus bob's acknowledgement once.
  std::vector<std::tuple<int, int, int64_t>> got, want;
  int acks = 0;
  uint64_t last_id = 0;
  for (const v1::AlarmEvent& e : handler.events()) {
    EXPECT_GT(e.id(), last_id);
    last_id = e.id();
    if (e.kind() == v1::AlarmEvent::KIND_ACKNOWLEDGED) {
      ++acks;
      continue;
    }
    got.emplace_back(e.kind() == v1::AlarmEvent::KIND_RAISED ? 1 : 2, e.detector(), e.start_ns());
  }
  for (const AlarmEvent& e : offline.events) {
    want.emplace_back(e.kind == AlarmEvent::Kind::kRaised ? 1 : 2, e.detector, e.start_ns);
  }
  ASSERT_GE(got.size(), want.size());
  got.resize(want.size());  // those the close produced come after
  EXPECT_EQ(got, want);
  EXPECT_EQ(acks, 1);

  // The second server's record holds the acknowledgement, of the same episode.
  int recorded = 0;
  for (const v1::AlarmEvent& e : summary->alarms()) {
    if (e.kind() != v1::AlarmEvent::KIND_ACKNOWLEDGED) continue;
    ++recorded;
    EXPECT_EQ(e.start_ns(), raised.start_ns());
    EXPECT_EQ(e.detector(), raised.detector());
    EXPECT_EQ(e.acknowledged_by(), "bob");
    EXPECT_EQ(e.note(), "checked the valve");
  }
  EXPECT_EQ(recorded, 1);
}

TEST(KeptRunTest, ABatchPastTheMemoryLimitIsRefusedAndNotSentAndTheRunGoesOnUnkept) {
  TestServer server;
  Started run = CreateOn(server, "kept-small", /*keep=*/true);
  const ReferenceRun& reference = ReferenceRun::Get();
  const int64_t per_sample = 8 * (1 + static_cast<int64_t>(reference.recording.channel_names.size()));
  run.spec.keep.max_bytes = 1'000 * per_sample;  // room for 1000 samples
  CollectingHandler handler(4);
  absl::StatusOr<std::unique_ptr<client::KeptRun>> kept =
      client::KeptRun::Start(run.spec, run.channel, run.session, &handler);
  ASSERT_TRUE(kept.ok()) << kept.status();
  ASSERT_TRUE((*kept)->Send(reference.Batch(0, 600, 0)).ok());
  ASSERT_TRUE((*kept)->Send(reference.Batch(600, 1000, 0)).ok());
  EXPECT_FALSE((*kept)->refused_at_keep_limit());
  const absl::StatusOr<int64_t> refused = (*kept)->Send(reference.Batch(1000, 1001, 0));
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(refused.status().message(), HasSubstr("the batch at sequence 1000 (1 samples)"));
  EXPECT_THAT(refused.status().message(), HasSubstr("(1000 samples kept); it was not sent"));
  EXPECT_TRUE((*kept)->refused_at_keep_limit()) << "what `hotfire stream` tells from a server's quota";
  // Going on unkept, as `hotfire stream` does: the same batch is sent, nothing held any more.
  (*kept)->StopKeeping();
  ASSERT_TRUE((*kept)->Send(reference.Batch(1000, 1001, 0)).ok());
  EXPECT_FALSE((*kept)->refused_at_keep_limit());
  EXPECT_EQ((*kept)->kept_bytes(), 0);
  absl::StatusOr<v1::RunSummary> summary = (*kept)->Close("limit");
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->session().next_sequence(), 1001);
}

TEST(KeptRunTest, WithoutKeepingALostSessionStopsTheRunWithSessionLost) {
  auto first = std::make_unique<TestServer>();
  TestServer second;
  Started run = CreateOn(*first, "plain", /*keep=*/false);
  // The session's calls reach the second instance, which did not issue its id: lost.
  run.spec.connection.target = Address(second);
  absl::StatusOr<client::SessionClient> to_second = client::SessionClient::Connect(run.spec.connection);
  ASSERT_TRUE(to_second.ok());
  CollectingHandler handler(4);
  absl::StatusOr<std::unique_ptr<client::KeptRun>> kept =
      client::KeptRun::Start(run.spec, to_second->channel(), run.session, &handler);
  ASSERT_FALSE(kept.ok());
  EXPECT_TRUE(client::IsSessionLost(kept.status())) << kept.status();
}

TEST(KeptRunTest, BadKeepOptionsAreInvalidArgumentsNamingTheOption) {
  TestServer server;
  Started run = CreateOn(server, "bad-options", /*keep=*/true);
  CollectingHandler handler(4);
  run.spec.keep.max_moves = 101;
  EXPECT_EQ(client::KeptRun::Start(run.spec, run.channel, run.session, &handler).status().message(),
            "keep.max_moves: must be in [0, 100], got 101");
  run.spec.keep.max_moves = 1;
  run.spec.keep.max_bytes = 0;
  EXPECT_EQ(client::KeptRun::Start(run.spec, run.channel, run.session, &handler).status().message(),
            "keep.max_bytes: must be >= 1, got 0");
  run.spec.keep.max_bytes = 1;
  run.spec.keep.move_after = absl::ZeroDuration();
  EXPECT_EQ(client::KeptRun::Start(run.spec, run.channel, run.session, &handler).status().message(),
            "keep.move_after: must be > 0, got 0");
}

}  // namespace
}  // namespace hotfire::service::testing
