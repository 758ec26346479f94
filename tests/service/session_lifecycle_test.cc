// Session calls through gRPC: idempotent create, tenants and roles, limits, close, the idle
// timeout, watching, acknowledgements and server info.
#include <pthread.h>

#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/strings/str_replace.h"
#include "absl/time/clock.h"
#include "gtest/gtest.h"
#include "test_server.h"
#include "test_stream.h"

namespace hotfire::service::testing {
namespace {

v1::CreateSessionRequest ReferenceRequest(const std::string& run_id) {
  v1::CreateSessionRequest request;
  request.set_run_id(run_id);
  *request.mutable_config() = ReferenceRun::Get().config;
  request.mutable_config()->set_run_id(run_id);
  request.mutable_record()->set_bench("test-bench");
  return request;
}

grpc::Status Create(TestServer& server, std::string_view token, const v1::CreateSessionRequest& request,
                    v1::CreateSessionResponse* response) {
  return server.stub().CreateSession(TestServer::Context(token).get(), request, response);
}

TEST(SessionLifecycleTest, CreatingTheSameRunTwiceReturnsTheSameSession) {
  TestServer server;
  v1::CreateSessionResponse first, second;
  ASSERT_TRUE(Create(server, kWriterToken, ReferenceRequest("run-1"), &first).ok());
  ASSERT_TRUE(Create(server, kWriterToken, ReferenceRequest("run-1"), &second).ok());
  EXPECT_TRUE(first.created());
  EXPECT_FALSE(second.created());
  EXPECT_EQ(first.session().session_id(), second.session().session_id());
  EXPECT_EQ(first.session().config_sha256().size(), 64u);
}

TEST(SessionLifecycleTest, CreatingTheSameRunWithAnotherConfigurationIsAlreadyExists) {
  TestServer server;
  v1::CreateSessionResponse response;
  ASSERT_TRUE(Create(server, kWriterToken, ReferenceRequest("run-1"), &response).ok());
  v1::CreateSessionRequest changed = ReferenceRequest("run-1");
  changed.mutable_config()->mutable_detectors(0)->mutable_cusum()->set_threshold_factor(5);
  const grpc::Status status = Create(server, kWriterToken, changed, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "run-1")) << status.error_message();
}

TEST(SessionLifecycleTest, TheSameRunIdInAnotherTenantIsAnotherSession) {
  TestServer server;
  v1::CreateSessionResponse mine, theirs;
  ASSERT_TRUE(Create(server, kWriterToken, ReferenceRequest("run-1"), &mine).ok());
  ASSERT_TRUE(Create(server, kOtherWriterToken, ReferenceRequest("run-1"), &theirs).ok());
  EXPECT_TRUE(theirs.created());
  EXPECT_NE(mine.session().session_id(), theirs.session().session_id());
}

TEST(SessionLifecycleTest, MissingOrUnknownTokensAreUnauthenticated) {
  TestServer server;
  v1::CreateSessionResponse response;
  grpc::Status missing = Create(server, "", ReferenceRequest("run-1"), &response);
  EXPECT_EQ(missing.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(absl::StrContains(missing.error_message(), "authorization")) << missing.error_message();
  EXPECT_EQ(Create(server, "not-a-token", ReferenceRequest("run-1"), &response).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
}

TEST(SessionLifecycleTest, AViewerCannotCreateOrClose) {
  TestServer server;
  v1::CreateSessionResponse response;
  const grpc::Status create = Create(server, kViewerToken, ReferenceRequest("run-1"), &response);
  EXPECT_EQ(create.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_TRUE(absl::StrContains(create.error_message(), "viewer")) << create.error_message();
  const v1::Session session = server.CreateReference("run-2");
  v1::CloseSessionRequest close;
  close.set_session_id(session.session_id());
  v1::CloseSessionResponse closed;
  EXPECT_EQ(server.stub().CloseSession(TestServer::Context(kViewerToken).get(), close, &closed).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
}

TEST(SessionLifecycleTest, AnotherTenantsSessionIsNotFoundWithTheSameMessageAsNoSession) {
  TestServer server;
  const v1::Session session = server.CreateReference("run-1");
  v1::GetSessionRequest theirs, nobody;
  theirs.set_session_id(session.session_id());
  nobody.set_session_id("s-0000000000000000");
  v1::Session out;
  const grpc::Status a = server.stub().GetSession(TestServer::Context(kOtherWriterToken).get(), theirs, &out);
  const grpc::Status b = server.stub().GetSession(TestServer::Context(kOtherWriterToken).get(), nobody, &out);
  EXPECT_EQ(a.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(b.error_code(), grpc::StatusCode::NOT_FOUND);
  // The messages differ only by the id the caller gave.
  EXPECT_EQ(absl::StrReplaceAll(a.error_message(), {{session.session_id(), "ID"}}),
            absl::StrReplaceAll(b.error_message(), {{"s-0000000000000000", "ID"}}));
  v1::ListSessionsRequest list;
  v1::ListSessionsResponse listed;
  ASSERT_TRUE(server.stub().ListSessions(TestServer::Context(kOtherWriterToken).get(), list, &listed).ok());
  EXPECT_EQ(listed.sessions_size(), 0);
}

TEST(SessionLifecycleTest, AnInvalidConfigurationIsRefusedNamingTheField) {
  TestServer server;
  v1::CreateSessionRequest request = ReferenceRequest("bad");
  request.mutable_config()->mutable_detectors(1)->mutable_delta()->mutable_theta()->set_samples(1);
  v1::CreateSessionResponse response;
  const grpc::Status status = Create(server, kWriterToken, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "detectors[1]")) << status.error_message();
  EXPECT_TRUE(absl::StrContains(status.error_message(), "theta")) << status.error_message();
}

TEST(SessionLifecycleTest, ThetaBeyondTheServersLimitIsResourceExhaustedNamingTheLimit) {
  server::SessionLimits limits;
  limits.max_theta_samples = 1000;
  TestServer server(limits);
  v1::CreateSessionRequest request = ReferenceRequest("big");
  request.mutable_config()->mutable_detectors(0)->mutable_delta()->mutable_theta()->set_samples(5000);
  v1::CreateSessionResponse response;
  const grpc::Status status = Create(server, kWriterToken, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "1000")) << status.error_message();
}

TEST(SessionLifecycleTest, TheSampleRateQuotaIsCheckedAtCreate) {
  server::QuotaDefaults quotas;
  quotas.max_samples_per_second = 2500;  // two 1 kHz runs fit, a third does not
  TestServer server({}, {}, {}, quotas);
  v1::CreateSessionResponse response;
  ASSERT_TRUE(Create(server, kWriterToken, ReferenceRequest("a"), &response).ok());
  ASSERT_TRUE(Create(server, kWriterToken, ReferenceRequest("b"), &response).ok());
  const grpc::Status third = Create(server, kWriterToken, ReferenceRequest("c"), &response);
  EXPECT_EQ(third.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_TRUE(absl::StrContains(third.error_message(), "2500")) << third.error_message();
  // Asking again for an existing run is not a new load.
  EXPECT_TRUE(Create(server, kWriterToken, ReferenceRequest("a"), &response).ok());
}

TEST(SessionLifecycleTest, AClosedSessionCannotBeWrittenAgain) {
  const ReferenceRun& run = ReferenceRun::Get();
  TestServer server;
  const v1::Session session = server.CreateReference("closing");
  TestStream stream(server.stub(), kWriterToken);
  ASSERT_TRUE(stream.Attach(session.session_id()));
  for (int64_t begin = 0; begin < 40'000; begin += 5'000) {  // into the leak: an episode is open
    ASSERT_TRUE(stream.Send(run.Batch(begin, begin + 5'000, begin)));
  }
  ASSERT_TRUE(stream.WaitProcessed(39'999));
  v1::CloseSessionRequest close;
  close.set_session_id(session.session_id());
  close.set_reason("end of test");
  v1::CloseSessionResponse closed;
  ASSERT_TRUE(server.stub().CloseSession(TestServer::Context(kWriterToken).get(), close, &closed).ok());
  EXPECT_EQ(closed.summary().session().state(), v1::SESSION_STATE_CLOSED);
  EXPECT_EQ(closed.summary().session().counts().samples_processed(), 40'000);
  // The open stream is told and ended cleanly.
  EXPECT_TRUE(stream.Finish().ok());
  bool notice = false;
  for (const auto& r : stream.Received()) notice |= r.has_notice() && r.notice().kind() == v1::Notice::KIND_SESSION_CLOSED;
  EXPECT_TRUE(notice);
  // A new attach is refused.
  TestStream again(server.stub(), kWriterToken);
  ASSERT_TRUE(again.Attach(session.session_id()));
  EXPECT_EQ(again.Finish().error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  // Closing again returns the same summary.
  v1::CloseSessionResponse twice;
  ASSERT_TRUE(server.stub().CloseSession(TestServer::Context(kWriterToken).get(), close, &twice).ok());
  EXPECT_EQ(twice.summary().alarms_size(), closed.summary().alarms_size());
}

TEST(SessionLifecycleTest, AnIdleSessionExpiresAndItsStreamIsTold) {
  server::RegistryOptions options;
  options.idle_timeout = absl::Seconds(5);
  TestServer server({}, options);
  const v1::Session session = server.CreateReference("idle");
  TestStream stream(server.stub(), kWriterToken);
  ASSERT_TRUE(stream.Attach(session.session_id()));
  ASSERT_TRUE(stream.Send(ReferenceRun::Get().Batch(0, 100, 0)));
  ASSERT_TRUE(stream.WaitProcessed(99));
  EXPECT_TRUE(server.registry().Sweep(absl::Now() + absl::Seconds(1)).empty());  // not idle yet
  const auto expired = server.registry().Sweep(absl::Now() + absl::Seconds(6));
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_TRUE(stream.Finish().ok());
  v1::GetSessionRequest get;
  get.set_session_id(session.session_id());
  v1::Session now;
  ASSERT_TRUE(server.stub().GetSession(TestServer::Context(kViewerToken).get(), get, &now).ok());
  EXPECT_EQ(now.state(), v1::SESSION_STATE_EXPIRED);
  EXPECT_EQ(now.counts().samples_processed(), 100);
}

TEST(SessionLifecycleTest, AWatcherSeesEveryEventAndDecimatedOutputs) {
  const ReferenceRun& run = ReferenceRun::Get();
  TestServer server;
  const v1::Session session = server.CreateReference("watched");
  v1::WatchRequest request;
  request.set_session_id(session.session_id());
  request.set_max_points_per_second(50);
  auto context = TestServer::Context(kViewerToken);
  auto watch = server.stub().WatchSession(context.get(), request);
  v1::WatchResponse first;
  ASSERT_TRUE(watch->Read(&first));
  ASSERT_TRUE(first.has_session());
  TestStream stream(server.stub(), kWriterToken);
  ASSERT_TRUE(stream.Attach(session.session_id()));
  for (int64_t begin = 0; begin < run.recording.size(); begin += 1000) {
    ASSERT_TRUE(stream.Send(run.Batch(begin, begin + 1000, begin)));
  }
  ASSERT_TRUE(stream.WaitProcessed(run.recording.size() - 1));
  v1::CloseSessionRequest close;
  close.set_session_id(session.session_id());
  v1::CloseSessionResponse closed;
  ASSERT_TRUE(server.stub().CloseSession(TestServer::Context(kWriterToken).get(), close, &closed).ok());
  std::vector<v1::AlarmEvent> watched_events;
  int64_t buckets = 0, samples = 0;
  v1::WatchResponse response;
  while (watch->Read(&response)) {
    if (response.has_event()) watched_events.push_back(response.event());
    if (response.has_outputs()) {
      buckets += response.outputs().t_start_ns_size();
      for (int s : response.outputs().samples()) samples += s;
    }
  }
  EXPECT_TRUE(watch->Finish().ok());
  // Every event the bench stream got, the watcher got too, with the same ids.
  std::vector<v1::AlarmEvent> bench_events = TestStream::Events(stream.Received());
  for (const auto& e : TestStream::Events(std::vector<v1::StreamResponse>())) bench_events.push_back(e);
  ASSERT_FALSE(watched_events.empty());
  for (size_t i = 0; i < bench_events.size(); ++i) {
    ASSERT_LT(i, watched_events.size());
    EXPECT_EQ(watched_events[i].id(), bench_events[i].id());
  }
  // 60 s at 50 points per second: 20-sample buckets, 3000 of them.
  EXPECT_EQ(samples, run.recording.size());
  EXPECT_EQ(buckets, run.recording.size() / 20);
}

TEST(SessionLifecycleTest, ServerInfoReportsTheLimitsThatApplyToTheCaller) {
  server::SessionLimits limits;
  limits.max_batch_samples = 1234;
  TestServer server(limits);
  v1::ServerInfo info;
  ASSERT_TRUE(server.stub().GetServerInfo(TestServer::Context(kViewerToken).get(), {}, &info).ok());
  EXPECT_EQ(info.api_version(), "hotfire.v1.0");
  EXPECT_EQ(info.tenant(), "bench");
  EXPECT_EQ(info.role(), "viewer");
  EXPECT_EQ(info.limits().max_batch_samples(), 1234);
}

TEST(SessionLifecycleTest, AnOperatorAcknowledgesAnAlarmAndTheStreamSeesIt) {
  const ReferenceRun& run = ReferenceRun::Get();
  TestServer server;
  const v1::Session session = server.CreateReference("ack");
  TestStream stream(server.stub(), kWriterToken);
  ASSERT_TRUE(stream.Attach(session.session_id()));
  for (int64_t begin = 0; begin < 45'000; begin += 5'000) {
    ASSERT_TRUE(stream.Send(run.Batch(begin, begin + 5'000, begin)));
  }
  ASSERT_TRUE(stream.WaitProcessed(44'999));
  uint64_t raised = 0;
  for (const auto& e : TestStream::Events(stream.Received())) {
    if (e.kind() == v1::AlarmEvent::KIND_RAISED && raised == 0) raised = e.id();
  }
  ASSERT_NE(raised, 0u) << "the reference run raises an alarm during its leak";
  v1::AcknowledgeAlarmRequest ack;
  ack.set_session_id(session.session_id());
  ack.mutable_acknowledge()->set_event_id(raised);
  ack.mutable_acknowledge()->set_by("test director");
  v1::AlarmEvent acknowledged;
  EXPECT_EQ(server.stub().AcknowledgeAlarm(TestServer::Context(kViewerToken).get(), ack, &acknowledged).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  ASSERT_TRUE(server.stub().AcknowledgeAlarm(TestServer::Context(kOperatorToken).get(), ack, &acknowledged).ok());
  EXPECT_EQ(acknowledged.kind(), v1::AlarmEvent::KIND_ACKNOWLEDGED);
  EXPECT_EQ(acknowledged.episode_event_id(), raised);
  EXPECT_EQ(acknowledged.acknowledged_by(), "test director");
  ASSERT_TRUE(stream.WaitUntil([&](const auto& r) {
    for (const auto& m : r) {
      if (m.has_event() && m.event().kind() == v1::AlarmEvent::KIND_ACKNOWLEDGED) return true;
    }
    return false;
  }));
  v1::ExportSessionRequest export_request;
  export_request.set_session_id(session.session_id());
  v1::RunExport exported;
  ASSERT_TRUE(server.stub().ExportSession(TestServer::Context(kViewerToken).get(), export_request, &exported).ok());
  EXPECT_EQ(exported.build_version(), "test");
  bool recorded = false;
  for (const auto& e : exported.summary().alarms()) recorded |= e.acknowledged_by() == "test director";
  EXPECT_TRUE(recorded);
}

// A factory that builds the real session, and first says on which thread it runs and waits for
// `release` when the run id starts with "held".
struct HeldBuilds {
  absl::Mutex mu;
  std::vector<std::string> threads ABSL_GUARDED_BY(mu);
  int held ABSL_GUARDED_BY(mu) = 0;  // builds waiting for `release` now
  absl::Notification release;

  server::RegistryOptions::SessionFactory Factory() {
    return [this](std::string id, std::string tenant, const v1::CreateSessionRequest& request,
                  const server::SessionLimits& limits, absl::Time now) {
      char name[16] = {};
      pthread_getname_np(pthread_self(), name, sizeof(name));
      {
        absl::MutexLock lock(&mu);
        threads.push_back(name);
      }
      if (absl::StartsWith(request.run_id(), "held")) {
        {
          absl::MutexLock lock(&mu);
          ++held;
        }
        release.WaitForNotification();
        absl::MutexLock lock(&mu);
        --held;
      }
      return server::Session::Create(std::move(id), std::move(tenant), request, limits, now);
    };
  }
};

TEST(SessionLifecycleTest, TheSessionIsBuiltOnTheServiceCreateThreadsNotInTheGrpcReaction) {
  HeldBuilds builds;
  server::RegistryOptions options;
  options.session_factory = builds.Factory();
  TestServer server({}, options);
  v1::CreateSessionResponse response;
  ASSERT_TRUE(Create(server, kWriterToken, ReferenceRequest("run-1"), &response).ok());
  EXPECT_TRUE(response.created());
  EXPECT_EQ(response.session().run_id(), "run-1");
  absl::MutexLock lock(&builds.mu);
  EXPECT_EQ(builds.threads, std::vector<std::string>{"hotfire-create"});
}

TEST(SessionLifecycleTest, CreatesPastTheBuildQueueAreResourceExhaustedAndTheQueuedOnesStillComplete) {
  HeldBuilds builds;
  server::RegistryOptions options;
  options.session_factory = builds.Factory();
  ServiceOptions service_options;
  service_options.create_threads = 1;
  service_options.create_max_queued = 1;
  TestServer server({}, options, service_options);
  // The one create thread holds the first build; one more create may wait for it.
  std::thread first([&] {
    v1::CreateSessionResponse response;
    EXPECT_TRUE(Create(server, kWriterToken, ReferenceRequest("held-1"), &response).ok());
  });
  {
    absl::MutexLock lock(&builds.mu);
    const auto one_held = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(builds.mu) { return builds.held == 1; };
    EXPECT_TRUE(builds.mu.AwaitWithTimeout(absl::Condition(&one_held), absl::Seconds(60)));
  }
  // Of two more, one waits in the queue and the other is refused at once, whichever comes first:
  // while the build is held, the only answer that can come back is the refusal.
  absl::Mutex mu;
  std::vector<grpc::Status> answers;  // in the order they came back
  const auto create = [&](const std::string& run_id) {
    v1::CreateSessionResponse response;
    const grpc::Status status = Create(server, kWriterToken, ReferenceRequest(run_id), &response);
    absl::MutexLock lock(&mu);
    answers.push_back(status);
  };
  std::thread second(create, "held-2");
  std::thread third(create, "held-3");
  {
    absl::MutexLock lock(&mu);
    const auto one_back = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) { return !answers.empty(); };
    EXPECT_TRUE(mu.AwaitWithTimeout(absl::Condition(&one_back), absl::Seconds(60)));
    if (!answers.empty()) {
      EXPECT_EQ(answers[0].error_code(), grpc::RESOURCE_EXHAUSTED);
      EXPECT_EQ(answers[0].error_message(),
                "CreateSession: 1 creates are already waiting to be built (the server's limit); retry with backoff");
    }
  }
  builds.release.Notify();
  first.join();
  second.join();
  third.join();
  ASSERT_EQ(answers.size(), 2u);
  EXPECT_TRUE(answers[1].ok()) << answers[1].error_message();  // the queued one, built once released
  EXPECT_EQ(server.registry().open_sessions(), 2);
}


}  // namespace
}  // namespace hotfire::service::testing
