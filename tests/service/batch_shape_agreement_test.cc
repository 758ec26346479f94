// The batch-shape rules on both sides of the bench stream (hotfire::protocol::BatchShape): a
// malformed batch that the C++ client's SampleStreamer::Send refuses, sent past it on a raw
// stream, is rejected by hotfired with the same reason's message, word for word.
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/sample_streamer.h"
#include "test_server.h"
#include "test_stream.h"

namespace hotfire::service::testing {
namespace {

struct Malformed {
  std::string what;
  v1::SampleBatch batch;  // first_sequence set for the raw stream's order below
  v1::BatchRejected::Reason reason;
  std::string message;  // typed from docs/service.md's forms
};

// In the order the raw stream sends them: the two size rejections consume nothing, each column
// rejection consumes its 100 sequence numbers.
std::vector<Malformed> MalformedBatches() {
  const ReferenceRun& run = ReferenceRun::Get();
  std::vector<Malformed> cases;
  v1::SampleBatch empty;
  cases.push_back({"empty", empty, v1::BatchRejected::REASON_EMPTY, "batch: no samples (t_ns is empty)"});
  cases.push_back({"too large", run.Batch(0, 10'001, 0), v1::BatchRejected::REASON_TOO_LARGE,
                   "batch: 10001 samples exceeds the limit of 10000 (max_batch_samples)"});
  v1::SampleBatch unknown = run.Batch(0, 100, 0);
  unknown.mutable_columns(1)->set_channel("p_outlet");
  cases.push_back({"unknown", unknown, v1::BatchRejected::REASON_UNKNOWN_CHANNEL,
                   "columns[1]: 'p_outlet' is not a channel of the run"});
  v1::SampleBatch duplicate = run.Batch(100, 200, 100);
  *duplicate.add_columns() = duplicate.columns(0);
  cases.push_back({"duplicate", duplicate, v1::BatchRejected::REASON_DUPLICATE_CHANNEL,
                   "columns[5]: channel 'p_in' already in columns[0]"});
  v1::SampleBatch ragged = run.Batch(200, 300, 200);
  ragged.mutable_columns(2)->mutable_values()->RemoveLast();
  cases.push_back({"ragged", ragged, v1::BatchRejected::REASON_RAGGED, "columns[2] ('q'): 99 values, t_ns has 100"});
  v1::SampleBatch missing = run.Batch(300, 400, 300);
  missing.mutable_columns()->DeleteSubrange(3, 1);
  cases.push_back({"missing", missing, v1::BatchRejected::REASON_MISSING_CHANNEL,
                   "channel 't_in' (channels[3]) has no column"});
  return cases;
}

TEST(BatchShapeAgreementTest, TheClientRefusesWithTheMessageTheServerRejectsWith) {
  TestServer server;
  const std::vector<Malformed> cases = MalformedBatches();

  // The server, past any client check.
  const v1::Session raw_session = server.CreateReference("shape-raw");
  TestStream stream(server.stub(), kWriterToken);
  ASSERT_TRUE(stream.Attach(raw_session.session_id()));
  for (const Malformed& c : cases) ASSERT_TRUE(stream.Send(c.batch)) << c.what;
  std::vector<v1::BatchRejected> rejected;
  ASSERT_TRUE(stream.WaitUntil([&](const std::vector<v1::StreamResponse>& received) {
    rejected.clear();
    for (const v1::StreamResponse& r : received) {
      if (r.has_rejected()) rejected.push_back(r.rejected());
    }
    return rejected.size() == cases.size();
  }));

  // The client, on a session of its own.
  const v1::Session session = server.CreateReference("shape-client");
  client::ConnectionOptions connection;
  connection.target = absl::StrCat("127.0.0.1:", server.port());
  connection.token = kWriterToken;
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = client::MakeChannel(connection);
  ASSERT_TRUE(channel.ok()) << channel.status();
  class Quiet : public client::StreamHandler {} handler;
  client::StreamerOptions options;
  options.max_batch_samples = 10'000;  // the server's limit, as ServerInfo states it
  absl::StatusOr<std::unique_ptr<client::SampleStreamer>> streamer =
      client::SampleStreamer::Start(*channel, connection, session.session_id(), &handler, options);
  ASSERT_TRUE(streamer.ok()) << streamer.status();

  for (size_t i = 0; i < cases.size(); ++i) {
    const Malformed& c = cases[i];
    EXPECT_EQ(rejected[i].reason(), c.reason) << c.what;
    EXPECT_EQ(rejected[i].message(), c.message) << c.what;
    v1::SampleBatch batch = c.batch;
    batch.set_first_sequence(0);
    const absl::StatusOr<int64_t> sent = (*streamer)->Send(batch);
    ASSERT_FALSE(sent.ok()) << c.what;
    EXPECT_EQ(sent.status().code(), absl::StatusCode::kInvalidArgument) << c.what;
    EXPECT_EQ(sent.status().message(), rejected[i].message()) << c.what;
  }
  // Nothing the client refused reached its session.
  (*streamer)->Stop();
  absl::StatusOr<std::shared_ptr<server::Session>> held = server.registry().Find("bench", session.session_id());
  ASSERT_TRUE(held.ok());
  EXPECT_EQ((*held)->Snapshot().counts().batches_rejected(), 0);
  EXPECT_EQ((*held)->Snapshot().next_sequence(), 0);
}

}  // namespace
}  // namespace hotfire::service::testing
