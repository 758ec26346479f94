// client::KeptRun against the real service in this process: two TestServers; the first is shut
// down in the middle of a kept run after an acknowledgement, and the run moves to the second.
// What the handler got equals the offline engine on every sample once; each alarm once; the
// acknowledgement is in the second server's record. Also: the bound, and the plain mode.
#include "hotfire/client/kept_run.h"

#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "collecting_handler.h"
#include "hotfire/client/run_session.h"
#include "hotfire/formats/run_config_proto.h"
#include "test_server.h"

namespace hotfire::service::testing {
namespace {

using ::testing::HasSubstr;

RunConfig CoreConfig() {
  absl::StatusOr<RunConfig> config = formats::RunConfigFromProto(ReferenceRun::Get().config);
  EXPECT_TRUE(config.ok()) << config.status();
  return *config;
}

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
bool WaitFor(Predicate done) {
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
  ASSERT_TRUE(WaitFor([&] { return !handler.events().empty(); }));
  const v1::AlarmEvent raised = handler.events().front();
  ASSERT_EQ(raised.kind(), v1::AlarmEvent::KIND_RAISED);
  ASSERT_TRUE((*kept)->Acknowledge(raised.id(), "bob", "checked the valve").ok());
  ASSERT_TRUE(WaitFor([&] {
    for (const v1::AlarmEvent& e : handler.events()) {
      if (e.kind() == v1::AlarmEvent::KIND_ACKNOWLEDGED) return true;
    }
    return false;
  }));
  ASSERT_TRUE(WaitFor([&] { return (*kept)->stats().processed_through == 38'499; }));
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

TEST(KeptRunTest, ABatchPastTheMemoryLimitIsRefusedAndNotSent) {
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
  const absl::StatusOr<int64_t> refused = (*kept)->Send(reference.Batch(1000, 1001, 0));
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(refused.status().message(), HasSubstr("the batch at sequence 1000 (1 samples)"));
  EXPECT_THAT(refused.status().message(), HasSubstr("(1000 samples kept); it was not sent"));
  absl::StatusOr<v1::RunSummary> summary = (*kept)->Close("limit");
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->session().next_sequence(), 1000);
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
