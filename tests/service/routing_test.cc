// Scaling past one machine (docs/scaling.md), as the service and the C++ client see it: session
// ids of another instance (or an earlier life of this one) answer "session lost" with its trailer,
// distinct from NOT_FOUND; the routing key must match the run; sessions name their instance.
#include <memory>
#include <string>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "gtest/gtest.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/client/session_client.h"
#include "test_server.h"

namespace hotfire::service::testing {
namespace {

server::RegistryOptions Instance(const std::string& name, uint32_t boot) {
  server::RegistryOptions options;
  options.instance_name = name;
  options.boot_id = boot;
  return options;
}

std::string Trailer(const grpc::ClientContext& context, const std::string& key) {
  const auto& trailers = context.GetServerTrailingMetadata();
  const auto it = trailers.find(key);
  return it == trailers.end() ? "" : std::string(it->second.data(), it->second.size());
}

v1::CreateSessionRequest Reference(const std::string& run_id) {
  v1::CreateSessionRequest request;
  request.set_run_id(run_id);
  *request.mutable_config() = ReferenceRun::Get().config;
  request.mutable_config()->set_run_id(run_id);
  return request;
}

TEST(RoutingTest, SessionsNameTheInstanceThatHoldsThem) {
  TestServer a({}, Instance("hotfired-0", 0xa));
  const v1::Session session = a.CreateReference("run-1");
  EXPECT_EQ(session.instance(), "hotfired-0");
  EXPECT_TRUE(absl::StartsWith(session.session_id(), "s-0000000a-")) << session.session_id();
  v1::GetSessionRequest get;
  get.set_session_id(session.session_id());
  v1::Session got;
  ASSERT_TRUE(a.stub().GetSession(TestServer::Context(kViewerToken).get(), get, &got).ok());
  EXPECT_EQ(got.instance(), "hotfired-0");
}

TEST(RoutingTest, AnotherInstancesSessionIsAbortedWithTheSessionLostTrailerOnEveryCall) {
  TestServer a({}, Instance("hotfired-0", 0xa));
  TestServer b({}, Instance("hotfired-1", 0xb));
  const std::string id = a.CreateReference("run-1").session_id();

  v1::GetSessionRequest get;
  get.set_session_id(id);
  v1::Session got;
  auto context = TestServer::Context(kWriterToken);
  const grpc::Status status = b.stub().GetSession(context.get(), get, &got);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::ABORTED);
  EXPECT_TRUE(absl::StrContains(status.error_message(), absl::StrCat("session ", id, " is lost"))) << status.error_message();
  EXPECT_EQ(Trailer(*context, "hotfire-reason"), "session-lost");

  v1::CloseSessionRequest close;
  close.set_session_id(id);
  v1::CloseSessionResponse closed;
  context = TestServer::Context(kWriterToken);
  EXPECT_EQ(b.stub().CloseSession(context.get(), close, &closed).error_code(), grpc::StatusCode::ABORTED);
  EXPECT_EQ(Trailer(*context, "hotfire-reason"), "session-lost");

  // The bench stream's attach.
  context = TestServer::Context(kWriterToken);
  auto stream = b.stub().StreamSamples(context.get());
  v1::StreamRequest attach;
  attach.mutable_attach()->set_session_id(id);
  ASSERT_TRUE(stream->Write(attach));
  v1::StreamResponse response;
  EXPECT_FALSE(stream->Read(&response)) << "no Attached for a lost session";
  const grpc::Status stream_status = stream->Finish();
  EXPECT_EQ(stream_status.error_code(), grpc::StatusCode::ABORTED);
  EXPECT_EQ(Trailer(*context, "hotfire-reason"), "session-lost");

  // A dashboard's watch.
  v1::WatchRequest watch;
  watch.set_session_id(id);
  context = TestServer::Context(kViewerToken);
  auto reader = b.stub().WatchSession(context.get(), watch);
  v1::WatchResponse watched;
  while (reader->Read(&watched)) {
  }
  EXPECT_EQ(reader->Finish().error_code(), grpc::StatusCode::ABORTED);
  EXPECT_EQ(Trailer(*context, "hotfire-reason"), "session-lost");

  // Not to be confused with an id b does not know, which has no reason.
  get.set_session_id(absl::StrCat("s-0000000b-", std::string(16, '0')));
  context = TestServer::Context(kWriterToken);
  EXPECT_EQ(b.stub().GetSession(context.get(), get, &got).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(Trailer(*context, "hotfire-reason"), "");
}

TEST(RoutingTest, ARoutingKeyThatIsNotTheRunsIdIsRefusedNamingBoth) {
  TestServer server;
  v1::CreateSessionResponse created;
  auto context = TestServer::Context(kWriterToken);
  context->AddMetadata("x-hotfire-run-id", "run-2");
  grpc::Status status = server.stub().CreateSession(context.get(), Reference("run-1"), &created);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "x-hotfire-run-id metadata: 'run-2'")) << status.error_message();
  EXPECT_TRUE(absl::StrContains(status.error_message(), "('run-1')")) << status.error_message();
  EXPECT_EQ(server.registry().open_sessions(), 0) << "nothing created";

  context = TestServer::Context(kWriterToken);
  context->AddMetadata("x-hotfire-run-id", "run-1");
  ASSERT_TRUE(server.stub().CreateSession(context.get(), Reference("run-1"), &created).ok());
  const std::string id = created.session().session_id();

  v1::GetSessionRequest get;
  get.set_session_id(id);
  v1::Session got;
  context = TestServer::Context(kWriterToken);
  context->AddMetadata("x-hotfire-run-id", "run-9");
  status = server.stub().GetSession(context.get(), get, &got);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(absl::StrContains(status.error_message(), absl::StrCat("session ", id))) << status.error_message();

  v1::CloseSessionRequest close;
  close.set_session_id(id);
  v1::CloseSessionResponse closed;
  context = TestServer::Context(kWriterToken);
  context->AddMetadata("x-hotfire-run-id", "run-9");
  EXPECT_EQ(server.stub().CloseSession(context.get(), close, &closed).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(server.registry().open_sessions(), 1) << "a misrouted close closes nothing";

  context = TestServer::Context(kWriterToken);
  context->AddMetadata("x-hotfire-run-id", "run-9");
  auto stream = server.stub().StreamSamples(context.get());
  v1::StreamRequest attach;
  attach.mutable_attach()->set_session_id(id);
  ASSERT_TRUE(stream->Write(attach));
  v1::StreamResponse response;
  EXPECT_FALSE(stream->Read(&response));
  EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  // A very long key is cut in the message, not echoed whole.
  context = TestServer::Context(kWriterToken);
  context->AddMetadata("x-hotfire-run-id", std::string(4000, 'k'));
  status = server.stub().GetSession(context.get(), get, &got);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_LT(status.error_message().size(), 400u);
}

TEST(RoutingTest, WhenRequiredTheBenchCallsNeedTheKeyAndReadsDoNot) {
  ServiceOptions options;
  options.require_routing_key = true;
  TestServer server({}, {}, options);
  v1::CreateSessionResponse created;
  grpc::Status status = server.stub().CreateSession(TestServer::Context(kWriterToken).get(), Reference("run-1"), &created);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "x-hotfire-run-id metadata: missing")) << status.error_message();
  auto context = TestServer::Context(kWriterToken);
  context->AddMetadata("x-hotfire-run-id", "run-1");
  ASSERT_TRUE(server.stub().CreateSession(context.get(), Reference("run-1"), &created).ok());

  // A dashboard reading the session directly, without the key: fine.
  v1::GetSessionRequest get;
  get.set_session_id(created.session().session_id());
  v1::Session got;
  EXPECT_TRUE(server.stub().GetSession(TestServer::Context(kViewerToken).get(), get, &got).ok());

  // The bench stream without it: refused.
  context = TestServer::Context(kWriterToken);
  auto stream = server.stub().StreamSamples(context.get());
  v1::StreamRequest attach;
  attach.mutable_attach()->set_session_id(created.session().session_id());
  ASSERT_TRUE(stream->Write(attach));
  v1::StreamResponse response;
  EXPECT_FALSE(stream->Read(&response));
  EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

// The C++ client: the routing options go out as metadata, and the trailer comes back as
// IsSessionLost, which the streamer does not retry.
TEST(RoutingTest, TheClientSendsItsRoutingKeysAndSeesSessionLost) {
  TestServer a({}, Instance("hotfired-0", 0xa));
  TestServer b({}, Instance("hotfired-1", 0xb));
  client::ConnectionOptions connection;
  connection.target = absl::StrCat("127.0.0.1:", a.port());
  connection.token = kWriterToken;
  connection.run_id = "run-1";
  absl::StatusOr<client::SessionClient> to_a = client::SessionClient::Connect(connection);
  ASSERT_TRUE(to_a.ok()) << to_a.status();
  absl::StatusOr<v1::CreateSessionResponse> created = to_a->CreateSession(Reference("run-1"));
  ASSERT_TRUE(created.ok()) << created.status();
  // The key is checked by the server: a client whose key is another run's is refused.
  client::ConnectionOptions wrong = connection;
  wrong.run_id = "run-2";
  absl::StatusOr<client::SessionClient> misrouted = client::SessionClient::Connect(wrong);
  ASSERT_TRUE(misrouted.ok());
  EXPECT_EQ(misrouted->GetSession(created->session().session_id()).status().code(),
            absl::StatusCode::kInvalidArgument);

  connection.target = absl::StrCat("127.0.0.1:", b.port());
  connection.instance = created->session().instance();
  absl::StatusOr<client::SessionClient> to_b = client::SessionClient::Connect(connection);
  ASSERT_TRUE(to_b.ok());
  const absl::Status lost = to_b->GetSession(created->session().session_id()).status();
  EXPECT_TRUE(client::IsSessionLost(lost)) << lost;
  EXPECT_EQ(lost.code(), absl::StatusCode::kAborted);
  EXPECT_EQ(client::StatusReason(lost), "session-lost");
  const absl::Status not_found = to_b->GetSession("s-0000000b-0000000000000000").status();
  EXPECT_EQ(not_found.code(), absl::StatusCode::kNotFound);
  EXPECT_FALSE(client::IsSessionLost(not_found));

  // The streamer stops at once with it (a retry could never find the session), rather than
  // reconnecting until give_up_after.
  class Quiet : public client::StreamHandler {} handler;
  client::StreamerOptions options;
  options.backoff.give_up_after = absl::Hours(1);
  absl::StatusOr<std::unique_ptr<client::SampleStreamer>> streamer = client::SampleStreamer::Start(
      to_b->channel(), connection, created->session().session_id(), &handler, options);
  ASSERT_FALSE(streamer.ok());
  EXPECT_TRUE(client::IsSessionLost(streamer.status())) << streamer.status();
  EXPECT_TRUE(absl::StrContains(streamer.status().message(), created->session().session_id()));
  // Not reported as a take-over, though both are ABORTED.
  EXPECT_FALSE(absl::StrContains(streamer.status().message(), "taken over")) << streamer.status();
}

}  // namespace
}  // namespace hotfire::service::testing
