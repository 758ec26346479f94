// The run archive behind the service (docs/archive.md): a run the registry has forgotten is
// still answered by GetSession, ExportSession and ListSessions (archived), for its own tenant
// only; the housekeeper moves closed runs into it and the registry forgets only what it holds.
#include <stdlib.h>

#include <filesystem>
#include <memory>
#include <string>

#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "absl/time/clock.h"
#include "gtest/gtest.h"
#include "hotfire/archive/run_archive.h"
#include "hotfire/server/housekeeper.h"
#include "hotfire/server/proto_time.h"
#include "support/proto_bytes.h"
#include "test_server.h"
#include "test_stream.h"

namespace hotfire::service::testing {
namespace {

using hotfire::testing::DeterministicBytes;

std::string MakeTempDir() {
  std::string pattern = ::testing::TempDir() + "/archive_service_XXXXXX";
  EXPECT_NE(mkdtemp(pattern.data()), nullptr);
  return pattern;
}

// A TestServer with a run archive in a fresh directory and closed runs kept 1 s in memory.
class ArchiveServiceTest : public ::testing::Test {
 protected:
  ArchiveServiceTest() : dir_(MakeTempDir()) {
    auto opened = archive::RunArchive::Open(dir_, {});
    EXPECT_TRUE(opened.ok()) << opened.status();
    archive_ = *std::move(opened);
    server::RegistryOptions registry;
    registry.closed_retention = absl::Seconds(1);
    registry.idle_timeout = absl::Minutes(10);
    registry.forget_only_archived = true;
    ServiceOptions service;
    service.archive = archive_.get();
    server_ = std::make_unique<TestServer>(server::SessionLimits{}, registry, service);
    housekeeper_ = std::make_unique<server::Housekeeper>(&server_->registry(), archive_.get(),
                                                         server::HousekeeperOptions{"test"});
  }
  ~ArchiveServiceTest() override {
    housekeeper_.reset();
    server_.reset();
    archive_.reset();
    std::filesystem::remove_all(dir_);
  }

  // Creates run `run_id` on `bench`, streams samples [0, n), closes it.
  v1::RunSummary RunAndClose(const std::string& run_id, const std::string& bench, int64_t n) {
    const ReferenceRun& run = ReferenceRun::Get();
    v1::CreateSessionRequest request;
    request.set_run_id(run_id);
    *request.mutable_config() = run.config;
    request.mutable_config()->set_run_id(run_id);
    request.mutable_record()->set_bench(bench);
    request.mutable_record()->set_operator_name("night shift");
    v1::CreateSessionResponse created;
    EXPECT_TRUE(server_->stub().CreateSession(TestServer::Context(kWriterToken).get(), request, &created).ok());
    const std::string id = created.session().session_id();
    if (n > 0) {
      TestStream stream(server_->stub(), kWriterToken);
      EXPECT_TRUE(stream.Attach(id));
      for (int64_t begin = 0; begin < n; begin += 5'000) {
        EXPECT_TRUE(stream.Send(run.Batch(begin, std::min(n, begin + 5'000), begin)));
      }
      EXPECT_TRUE(stream.WaitProcessed(n - 1));
      stream.WritesDone();
      stream.Finish();
    }
    v1::CloseSessionRequest close;
    close.set_session_id(id);
    close.set_reason("end of firing");
    v1::CloseSessionResponse closed;
    EXPECT_TRUE(server_->stub().CloseSession(TestServer::Context(kWriterToken).get(), close, &closed).ok());
    return closed.summary();
  }

  grpc::Status Get(std::string_view token, const std::string& id, v1::Session* session) {
    v1::GetSessionRequest request;
    request.set_session_id(id);
    return server_->stub().GetSession(TestServer::Context(token).get(), request, session);
  }
  grpc::Status Export(std::string_view token, const std::string& id, v1::RunExport* bundle) {
    v1::ExportSessionRequest request;
    request.set_session_id(id);
    return server_->stub().ExportSession(TestServer::Context(token).get(), request, bundle);
  }
  grpc::Status List(const v1::ListSessionsRequest& request, v1::ListSessionsResponse* response,
                    std::string_view token = kViewerToken) {
    return server_->stub().ListSessions(TestServer::Context(token).get(), request, response);
  }

  const std::string dir_;
  std::unique_ptr<archive::RunArchive> archive_;
  std::unique_ptr<TestServer> server_;
  std::unique_ptr<server::Housekeeper> housekeeper_;
};

TEST_F(ArchiveServiceTest, AForgottenRunIsStillAnsweredFromTheArchiveWithTheBundleOfItsClose) {
  const v1::RunSummary summary = RunAndClose("firing-7", "mascotte", 45'000);  // into the leak
  const std::string id = summary.session().session_id();
  ASSERT_GT(summary.alarms_size(), 0) << "the reference run raises alarms in its leak";
  v1::RunExport live;
  ASSERT_TRUE(Export(kViewerToken, id, &live).ok());

  // Kept past its retention while not archived; then archived, then forgotten.
  const absl::Time now = absl::Now();
  server_->registry().Sweep(now + absl::Seconds(5));
  ASSERT_TRUE(server_->registry().Find("bench", id).ok()) << "forgotten before it was archived";
  const server::Housekeeper::Pass first = housekeeper_->RunOnce(now);
  ASSERT_EQ(first.archived.size(), 1u);
  EXPECT_TRUE(first.archive_failures.empty());
  EXPECT_TRUE(first.retention_ran);
  EXPECT_TRUE(housekeeper_->RunOnce(now).archived.empty()) << "stored twice";
  housekeeper_->RunOnce(now + absl::Seconds(5));
  ASSERT_TRUE(absl::IsNotFound(server_->registry().Find("bench", id).status()));

  v1::Session session;
  ASSERT_TRUE(Get(kViewerToken, id, &session).ok());
  EXPECT_TRUE(session.archived());
  EXPECT_EQ(session.state(), v1::SESSION_STATE_CLOSED);
  EXPECT_EQ(session.run_id(), "firing-7");
  EXPECT_EQ(session.record().bench(), "mascotte");
  EXPECT_EQ(session.counts().samples_processed(), 45'000);
  EXPECT_EQ(session.counts().alarms_raised(), summary.session().counts().alarms_raised());

  v1::RunExport archived;
  ASSERT_TRUE(Export(kViewerToken, id, &archived).ok());
  EXPECT_EQ(DeterministicBytes(archived), DeterministicBytes(live)) << "the archive's bundle is the one the run had at its close";
  EXPECT_EQ(archived.summary().alarms_size(), summary.alarms_size());
}

TEST_F(ArchiveServiceTest, AnotherTenantsArchivedRunIsNotFoundLikeARunThatNeverWas) {
  const std::string id = RunAndClose("theirs", "mascotte", 0).session().session_id();
  housekeeper_->RunOnce(absl::Now());
  housekeeper_->RunOnce(absl::Now() + absl::Seconds(5));
  ASSERT_TRUE(absl::IsNotFound(server_->registry().Find("bench", id).status()));
  v1::Session session;
  const grpc::Status other = Get(kOtherWriterToken, id, &session);
  EXPECT_EQ(other.error_code(), grpc::StatusCode::NOT_FOUND);
  // An id of this instance's form that it never issued.
  const std::string never = absl::StrFormat("s-%08x-0000000000000000", server_->registry().boot_id());
  const grpc::Status missing = Get(kViewerToken, never, &session);
  EXPECT_EQ(missing.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(other.error_message(), absl::StrReplaceAll(missing.error_message(), {{never, id}}));
  v1::RunExport bundle;
  EXPECT_EQ(Export(kOtherWriterToken, id, &bundle).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::ListSessionsRequest request;
  request.set_archived(true);
  v1::ListSessionsResponse listed;
  ASSERT_TRUE(List(request, &listed, kOtherWriterToken).ok());
  EXPECT_EQ(listed.sessions_size(), 0);
}

TEST_F(ArchiveServiceTest, TheArchiveIsListedNewestFirstByBenchStateAndTimePaged) {
  const std::string a1 = RunAndClose("a1", "bench-a", 0).session().session_id();
  const std::string b1 = RunAndClose("b1", "bench-b", 0).session().session_id();
  const std::string a2 = RunAndClose("a2", "bench-a", 0).session().session_id();
  // Still open: not in the archive.
  server_->CreateReference("open-run");
  ASSERT_EQ(housekeeper_->RunOnce(absl::Now()).archived.size(), 3u);

  v1::ListSessionsRequest request;
  request.set_archived(true);
  v1::ListSessionsResponse all;
  ASSERT_TRUE(List(request, &all).ok());
  ASSERT_EQ(all.sessions_size(), 3);
  EXPECT_EQ(all.sessions(0).session_id(), a2);
  EXPECT_EQ(all.sessions(1).session_id(), b1);
  EXPECT_EQ(all.sessions(2).session_id(), a1);
  for (const v1::Session& s : all.sessions()) EXPECT_TRUE(s.archived());
  EXPECT_TRUE(all.next_page_token().empty());

  request.set_bench("bench-a");
  request.set_page_size(1);
  v1::ListSessionsResponse page1, page2;
  ASSERT_TRUE(List(request, &page1).ok());
  ASSERT_EQ(page1.sessions_size(), 1);
  EXPECT_EQ(page1.sessions(0).session_id(), a2);
  ASSERT_FALSE(page1.next_page_token().empty());
  request.set_page_token(page1.next_page_token());
  ASSERT_TRUE(List(request, &page2).ok());
  ASSERT_EQ(page2.sessions_size(), 1);
  EXPECT_EQ(page2.sessions(0).session_id(), a1);

  v1::ListSessionsRequest expired;
  expired.set_archived(true);
  expired.set_state(v1::SESSION_STATE_EXPIRED);
  v1::ListSessionsResponse none;
  ASSERT_TRUE(List(expired, &none).ok());
  EXPECT_EQ(none.sessions_size(), 0);

  v1::ListSessionsRequest later;
  later.set_archived(true);
  *later.mutable_created_after() = server::TimestampFromTime(absl::Now() + absl::Hours(1));
  ASSERT_TRUE(List(later, &none).ok());
  EXPECT_EQ(none.sessions_size(), 0);
  v1::ListSessionsRequest earlier;
  earlier.set_archived(true);
  *earlier.mutable_created_before() = server::TimestampFromTime(absl::Now() + absl::Hours(1));
  v1::ListSessionsResponse three;
  ASSERT_TRUE(List(earlier, &three).ok());
  EXPECT_EQ(three.sessions_size(), 3);
}

TEST_F(ArchiveServiceTest, BadArchiveQueriesAreRefusedNamingTheField) {
  v1::ListSessionsRequest request;
  request.set_archived(true);
  request.mutable_created_after()->set_nanos(-1);
  v1::ListSessionsResponse response;
  grpc::Status status = List(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "created_after")) << status.error_message();

  request.clear_created_after();
  request.set_page_size(-1);
  status = List(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "page_size")) << status.error_message();
  // Above max_page_size (500) is clamped, not refused (AIP-158).
  request.set_page_size(501);
  status = List(request, &response);
  EXPECT_TRUE(status.ok()) << status.error_message();

  request.set_page_size(0);
  request.set_page_token("not-a-token");
  status = List(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "page_token")) << status.error_message();

  request.clear_page_token();
  request.set_state(static_cast<v1::SessionState>(99));
  status = List(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "state")) << status.error_message();
}

TEST_F(ArchiveServiceTest, AnIdleRunIsArchivedAsExpiredAndAnAbandonedOneNotAtAll) {
  const v1::Session idle = server_->CreateReference("idle");
  const absl::Time later = absl::Now() + absl::Minutes(11);
  const server::Housekeeper::Pass pass = housekeeper_->RunOnce(later);
  ASSERT_EQ(pass.expired.size(), 1u);
  ASSERT_EQ(pass.archived.size(), 1u);
  auto stored = archive_->Get("bench", idle.session_id());
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_EQ(stored->summary().session().state(), v1::SESSION_STATE_EXPIRED);

  // With a data directory, an abandoned run is kept open for the next start: not archived.
  const v1::Session left = server_->CreateReference("left-at-shutdown");
  server_->registry().AbandonAll(absl::Now());
  EXPECT_TRUE(housekeeper_->RunOnce(absl::Now()).archived.empty());
  EXPECT_TRUE(absl::IsNotFound(archive_->Get("bench", left.session_id()).status()));
}

TEST(ArchiveServiceWithoutArchiveTest, ListingTheArchiveIsAFailedPreconditionThatSaysWhy) {
  TestServer server;
  v1::ListSessionsRequest request;
  request.set_archived(true);
  v1::ListSessionsResponse response;
  const grpc::Status status = server.stub().ListSessions(TestServer::Context(kViewerToken).get(), request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_TRUE(absl::StrContains(status.error_message(), "--data_dir")) << status.error_message();
}

TEST(LiveListFilterTest, TheLiveListFiltersByBenchAndState) {
  server::RegistryOptions registry;
  TestServer server({}, registry);
  for (const auto& [run, bench] : std::vector<std::pair<std::string, std::string>>{
           {"x1", "bench-x"}, {"y1", "bench-y"}, {"x2", "bench-x"}}) {
    v1::CreateSessionRequest request;
    request.set_run_id(run);
    *request.mutable_config() = ReferenceRun::Get().config;
    request.mutable_config()->set_run_id(run);
    request.mutable_record()->set_bench(bench);
    v1::CreateSessionResponse created;
    ASSERT_TRUE(server.stub().CreateSession(TestServer::Context(kWriterToken).get(), request, &created).ok());
    if (run == "x1") {
      v1::CloseSessionRequest close;
      close.set_session_id(created.session().session_id());
      v1::CloseSessionResponse closed;
      ASSERT_TRUE(server.stub().CloseSession(TestServer::Context(kWriterToken).get(), close, &closed).ok());
    }
  }
  v1::ListSessionsRequest request;
  request.set_bench("bench-x");
  v1::ListSessionsResponse open_x;
  ASSERT_TRUE(server.stub().ListSessions(TestServer::Context(kViewerToken).get(), request, &open_x).ok());
  ASSERT_EQ(open_x.sessions_size(), 1);
  EXPECT_EQ(open_x.sessions(0).run_id(), "x2");
  EXPECT_FALSE(open_x.sessions(0).archived());
  request.set_include_closed(true);
  request.set_state(v1::SESSION_STATE_CLOSED);
  v1::ListSessionsResponse closed_x;
  ASSERT_TRUE(server.stub().ListSessions(TestServer::Context(kViewerToken).get(), request, &closed_x).ok());
  ASSERT_EQ(closed_x.sessions_size(), 1);
  EXPECT_EQ(closed_x.sessions(0).run_id(), "x1");
}

}  // namespace
}  // namespace hotfire::service::testing
