#include "hotfire/server/session_registry.h"

#include <atomic>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/protocol/status_reason.h"

namespace hotfire::server {
namespace {

using ::hotfire::protocol::IsSessionLost;
using ::hotfire::protocol::StatusReason;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;

const absl::Time kT0 = absl::FromUnixSeconds(1'700'000'000);

// A small run: one channel, one passthrough detector.
v1::CreateSessionRequest Request(const std::string& run_id, int detectors = 1) {
  v1::CreateSessionRequest request;
  request.set_run_id(run_id);
  request.mutable_record()->set_bench("bench");
  v1::Channel* channel = request.mutable_config()->add_channels();
  channel->set_name("r");
  channel->set_unit("1");
  for (int d = 0; d < detectors; ++d) {
    v1::Detector* detector = request.mutable_config()->add_detectors();
    detector->set_name(absl::StrCat("d", d));
    detector->mutable_passthrough()->set_channel("r");
    detector->mutable_delta()->set_method(v1::DELTA_METHOD_FIXED);
    detector->mutable_delta()->set_fixed_delta(1.0);
  }
  return request;
}

SessionRegistry::CreateResult MustCreate(SessionRegistry& registry, const std::string& tenant,
                                         const std::string& run_id, absl::Time now = kT0) {
  TenantAllowance allowance;
  allowance.max_open_sessions = 1000;
  absl::StatusOr<SessionRegistry::CreateResult> result = registry.Create(tenant, allowance, Request(run_id), now);
  EXPECT_TRUE(result.ok()) << result.status();
  return result.ok() ? *result : SessionRegistry::CreateResult{};
}

TEST(SessionRegistryTest, CreateIsIdempotentOnTheSameRequest) {
  SessionRegistry registry({}, {});
  const SessionRegistry::CreateResult first = MustCreate(registry, "acme", "run-1");
  EXPECT_TRUE(first.created);
  EXPECT_THAT(first.session->session_id(), MatchesRegex("s-[0-9a-f]{8}-[0-9a-f]{16}"));
  const SessionRegistry::CreateResult again = MustCreate(registry, "acme", "run-1");
  EXPECT_FALSE(again.created);
  EXPECT_EQ(again.session, first.session);
  // Also once closed (its summary is still kept).
  ASSERT_TRUE(registry.Close("acme", first.session->session_id(), "done", kT0).ok());
  const SessionRegistry::CreateResult closed = MustCreate(registry, "acme", "run-1");
  EXPECT_FALSE(closed.created);
  EXPECT_EQ(closed.session, first.session);
}

TEST(SessionRegistryTest, SameRunIdWithADifferentRequestIsAlreadyExists) {
  SessionRegistry registry({}, {});
  MustCreate(registry, "acme", "run-1");
  absl::StatusOr<SessionRegistry::CreateResult> other =
      registry.Create("acme", TenantAllowance{}, Request("run-1", 2), kT0);
  EXPECT_EQ(other.status().code(), absl::StatusCode::kAlreadyExists);
  EXPECT_THAT(other.status().message(), HasSubstr("run_id 'run-1'"));
  // Another tenant may use the same run id: a different session.
  const SessionRegistry::CreateResult theirs = MustCreate(registry, "globex", "run-1");
  EXPECT_TRUE(theirs.created);
}

TEST(SessionRegistryTest, SessionIdsCarryTheRegistrysBootIdAndSessionsItsInstanceName) {
  RegistryOptions options;
  options.boot_id = 0x1234abcd;
  options.instance_name = "hotfired-0";
  SessionRegistry registry(options, {});
  EXPECT_EQ(registry.boot_id(), 0x1234abcdu);
  const std::shared_ptr<Session> session = MustCreate(registry, "acme", "run-1").session;
  EXPECT_THAT(session->session_id(), MatchesRegex("s-1234abcd-[0-9a-f]{16}"));
  EXPECT_EQ(SessionRegistry::BootIdOf(session->session_id()), 0x1234abcdu);
  EXPECT_EQ(session->Snapshot().instance(), "hotfired-0");
  EXPECT_EQ(registry.Close("acme", session->session_id(), "done", kT0)->session().instance(), "hotfired-0");
}

TEST(SessionRegistryTest, WithoutAGivenBootIdEachRegistryDrawsItsOwn) {
  // Two lives of an instance must not share a boot id; drawn from 2^32 - 1 values, a repeat
  // among 20 registries has a probability of about 4e-8.
  std::set<uint32_t> boots;
  for (int i = 0; i < 20; ++i) {
    SessionRegistry registry({}, {});
    EXPECT_NE(registry.boot_id(), 0u);
    boots.insert(registry.boot_id());
    const std::string id = MustCreate(registry, "acme", "run").session->session_id();
    EXPECT_EQ(SessionRegistry::BootIdOf(id), registry.boot_id());
  }
  EXPECT_EQ(boots.size(), 20u);
}

TEST(SessionRegistryTest, BootIdOfAcceptsOnlyTheSessionIdForm) {
  EXPECT_EQ(SessionRegistry::BootIdOf("s-00000001-0123456789abcdef"), 1u);
  EXPECT_EQ(SessionRegistry::BootIdOf("s-ffffffff-0000000000000000"), 0xffffffffu);
  for (const char* bad : {"", "s-", "s-0000000000000000", "s-0000000A-0123456789abcdef", "x-00000001-0123456789abcdef",
                          "s-00000001_0123456789abcdef", "s-00000001-0123456789abcde", "s-00000001-0123456789abcdef0",
                          "s-+0000001-0123456789abcdef", "s-00000001-0123456789abcdeg"}) {
    EXPECT_EQ(SessionRegistry::BootIdOf(bad), std::nullopt) << bad;
  }
}

TEST(SessionRegistryTest, AnIdIssuedByAnotherBootIsSessionLostNotNotFound) {
  RegistryOptions a_options, b_options;
  a_options.boot_id = 0x0000000a;
  b_options.boot_id = 0x0000000b;
  b_options.instance_name = "hotfired-1";
  SessionRegistry a(a_options, {}), b(b_options, {});
  const std::string id = MustCreate(a, "acme", "run-1").session->session_id();
  absl::StatusOr<std::shared_ptr<Session>> lost = b.Find("acme", id);
  EXPECT_EQ(lost.status().code(), absl::StatusCode::kAborted);
  EXPECT_TRUE(IsSessionLost(lost.status()));
  EXPECT_THAT(lost.status().message(), HasSubstr(absl::StrCat("session ", id, " is lost")));
  EXPECT_THAT(lost.status().message(), HasSubstr("boot 0000000a"));
  EXPECT_THAT(lost.status().message(), HasSubstr("instance 'hotfired-1' boot 0000000b"));
  // Any tenant gets the same answer: b cannot know whose it was.
  EXPECT_TRUE(IsSessionLost(b.Find("globex", id).status()));
  EXPECT_TRUE(IsSessionLost(b.Close("acme", id, "", kT0).status()));
  // An id of b's own form that b does not know, or the old form: NOT_FOUND, not lost.
  for (const std::string& unknown : {std::string("s-0000000b-0123456789abcdef"), std::string("s-0000000000000000")}) {
    absl::StatusOr<std::shared_ptr<Session>> missing = b.Find("acme", unknown);
    EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound) << unknown;
    EXPECT_FALSE(IsSessionLost(missing.status()));
    EXPECT_EQ(StatusReason(missing.status()), "");
  }
  // And a's own session with the wrong tenant stays NOT_FOUND.
  EXPECT_EQ(a.Find("globex", id).status().code(), absl::StatusCode::kNotFound);
}

TEST(SessionRegistryTest, SessionIdsAreUnique) {
  SessionRegistry registry({}, {});
  std::set<std::string> ids;
  for (int i = 0; i < 200; ++i) ids.insert(MustCreate(registry, "acme", absl::StrCat("run-", i)).session->session_id());
  EXPECT_EQ(ids.size(), 200u);
}

TEST(SessionRegistryTest, AnotherTenantsSessionIsNotFoundWithTheSameMessage) {
  SessionRegistry registry({}, {});
  const std::string id = MustCreate(registry, "acme", "run-1").session->session_id();
  EXPECT_TRUE(registry.Find("acme", id).ok());
  absl::StatusOr<std::shared_ptr<Session>> theirs = registry.Find("globex", id);
  absl::StatusOr<std::shared_ptr<Session>> missing = registry.Find("globex", "s-0000000000000000");
  EXPECT_EQ(theirs.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(theirs.status().message(), absl::StrCat("session ", id, " not found"));
  EXPECT_EQ(missing.status().message(), "session s-0000000000000000 not found");
  EXPECT_EQ(registry.Close("globex", id, "", kT0).status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(registry.Find("acme", id).value()->open()) << "the other tenant could not close it";
  v1::ListSessionsRequest list;
  EXPECT_EQ(registry.List("globex", list)->sessions_size(), 0);
}

TEST(SessionRegistryTest, OpenSessionLimitsAreResourceExhaustedNamingTheLimit) {
  RegistryOptions options;
  options.max_sessions_total = 5;
  SessionRegistry registry(options, {});
  TenantAllowance allowance;
  allowance.max_open_sessions = 3;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(registry.Create("acme", allowance, Request(absl::StrCat("a", i)), kT0).ok());
  absl::StatusOr<SessionRegistry::CreateResult> over = registry.Create("acme", allowance, Request("a3"), kT0);
  EXPECT_EQ(over.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(over.status().message(), "open sessions: tenant 'acme' has 3 open, the limit is 3");
  for (int i = 0; i < 2; ++i) ASSERT_TRUE(registry.Create("globex", allowance, Request(absl::StrCat("g", i)), kT0).ok());
  over = registry.Create("initech", allowance, Request("i0"), kT0);
  EXPECT_EQ(over.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(over.status().message(), HasSubstr("the server has 5 open, the limit is 5 (max_sessions_total)"));
  // A closed session no longer counts.
  const std::string id = registry.Find("acme", registry.List("acme", {})->sessions(0).session_id()).value()->session_id();
  ASSERT_TRUE(registry.Close("acme", id, "", kT0).ok());
  EXPECT_EQ(registry.open_sessions(), 4);
  EXPECT_EQ(registry.open_sessions("acme"), 2);
  EXPECT_TRUE(registry.Create("acme", allowance, Request("a3"), kT0).ok());
}

// The sample-rate quota is the registry's, under its lock: 8 creates at once against an
// allowance that fits exactly 2 of their 1 kHz runs (the default rate) let exactly 2 through.
TEST(SessionRegistryTest, TheSampleRateAllowanceHoldsAgainstConcurrentCreates) {
  SessionRegistry registry({}, {});
  TenantAllowance allowance;
  allowance.max_open_sessions = 1000;
  allowance.max_samples_per_second = 2500;
  std::atomic<int> created{0};
  std::atomic<int> refused{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < 8; ++i) {
    threads.emplace_back([&, i] {
      absl::StatusOr<SessionRegistry::CreateResult> result =
          registry.Create("acme", allowance, Request(absl::StrCat("rate-", i)), kT0);
      if (result.ok()) {
        ++created;
      } else {
        EXPECT_EQ(result.status().code(), absl::StatusCode::kResourceExhausted) << result.status();
        EXPECT_THAT(std::string(result.status().message()),
                    HasSubstr("samples per second: tenant 'acme' has 2000 declared by its open sessions, this run "
                              "declares 1000, the limit is 2500"));
        ++refused;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(created.load(), 2);
  EXPECT_EQ(refused.load(), 6);
  // Another tenant has its own allowance.
  EXPECT_TRUE(registry.Create("other", allowance, Request("rate-0"), kT0).ok());
}

TEST(SessionRegistryTest, TheTenantsDetectorQuotaLowersTheServersLimit) {
  SessionRegistry registry({}, {});
  TenantAllowance allowance;
  allowance.max_detectors_per_session = 2;
  absl::StatusOr<SessionRegistry::CreateResult> result = registry.Create("acme", allowance, Request("run", 3), kT0);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(result.status().message(), "detectors: 3 exceeds the limit of 2 (max_detectors)");
  EXPECT_TRUE(registry.Create("acme", allowance, Request("run", 2), kT0).ok());
}

TEST(SessionRegistryTest, ValidationErrorsComeFromTheSession) {
  SessionRegistry registry({}, {});
  absl::StatusOr<SessionRegistry::CreateResult> result = registry.Create("acme", {}, Request("bad id"), kT0);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(registry.open_sessions(), 0);
}

TEST(SessionRegistryTest, PagesThroughEverySessionNewestFirstWithoutGapsOrDuplicates) {
  SessionRegistry registry({}, {});
  std::vector<std::string> created;
  for (int i = 0; i < 120; ++i) {
    created.push_back(MustCreate(registry, "acme", absl::StrCat("run-", i)).session->session_id());
    if (i % 10 == 0) MustCreate(registry, "globex", absl::StrCat("run-", i));  // interleaved, never listed
  }
  std::vector<std::string> listed;
  std::vector<int> page_sizes;
  v1::ListSessionsRequest request;
  request.set_page_size(50);
  do {
    absl::StatusOr<v1::ListSessionsResponse> page = registry.List("acme", request);
    ASSERT_TRUE(page.ok()) << page.status();
    page_sizes.push_back(page->sessions_size());
    for (const v1::Session& s : page->sessions()) {
      EXPECT_EQ(s.tenant(), "acme");
      listed.push_back(s.session_id());
    }
    request.set_page_token(page->next_page_token());
  } while (!request.page_token().empty());
  EXPECT_EQ(page_sizes, (std::vector<int>{50, 50, 20}));
  const std::vector<std::string> newest_first(created.rbegin(), created.rend());
  EXPECT_EQ(listed, newest_first);
}

TEST(SessionRegistryTest, ListLeavesClosedSessionsOutUnlessAsked) {
  SessionRegistry registry({}, {});
  const std::string a = MustCreate(registry, "acme", "a").session->session_id();
  const std::string b = MustCreate(registry, "acme", "b").session->session_id();
  ASSERT_TRUE(registry.Close("acme", a, "", kT0).ok());
  v1::ListSessionsRequest request;
  absl::StatusOr<v1::ListSessionsResponse> open = registry.List("acme", request);
  ASSERT_EQ(open->sessions_size(), 1);
  EXPECT_EQ(open->sessions(0).session_id(), b);
  request.set_include_closed(true);
  absl::StatusOr<v1::ListSessionsResponse> all = registry.List("acme", request);
  ASSERT_EQ(all->sessions_size(), 2);
  EXPECT_EQ(all->sessions(1).session_id(), a);
  EXPECT_EQ(all->sessions(1).state(), v1::SESSION_STATE_CLOSED);
  EXPECT_TRUE(all->next_page_token().empty());
}

TEST(SessionRegistryTest, BadPageTokensAndSizesAreInvalidArgument) {
  RegistryOptions options;
  options.max_page_size = 100;
  SessionRegistry registry(options, {});
  for (int i = 0; i < 3; ++i) MustCreate(registry, "acme", absl::StrCat("run-", i));
  v1::ListSessionsRequest request;
  for (const std::string& token :
       {std::string("garbage!"), absl::WebSafeBase64Escape("p1:999"), absl::WebSafeBase64Escape("p1:0"),
        absl::WebSafeBase64Escape("p1:abc"), absl::WebSafeBase64Escape("x1:2"), std::string("cDE6Mg==")}) {
    request.set_page_token(token);
    absl::StatusOr<v1::ListSessionsResponse> page = registry.List("acme", request);
    EXPECT_EQ(page.status().code(), absl::StatusCode::kInvalidArgument) << token;
    EXPECT_EQ(page.status().message(), "page_token: not a token from ListSessions");
  }
  request.clear_page_token();
  request.set_page_size(-1);
  EXPECT_EQ(registry.List("acme", request).status(), absl::InvalidArgumentError("page_size: must be >= 0, got -1"));
  // A genuine token from page 1 works.
  request.set_page_size(2);
  absl::StatusOr<v1::ListSessionsResponse> first = registry.List("acme", request);
  ASSERT_FALSE(first->next_page_token().empty());
  request.set_page_token(first->next_page_token());
  EXPECT_EQ(registry.List("acme", request)->sessions_size(), 1);
}

// AIP-158: a page_size above the maximum is served as the maximum, and the rest follows through
// next_page_token; 0 is the default.
TEST(SessionRegistryTest, APageSizeAboveTheMaximumIsClampedToIt) {
  RegistryOptions options;
  options.max_page_size = 2;
  options.default_page_size = 1;
  SessionRegistry registry(options, {});
  for (int i = 0; i < 5; ++i) MustCreate(registry, "acme", absl::StrCat("run-", i));
  EXPECT_EQ(*registry.PageSize(3), 2);
  EXPECT_EQ(*registry.PageSize(std::numeric_limits<int32_t>::max()), 2);
  EXPECT_EQ(*registry.PageSize(2), 2);
  EXPECT_EQ(*registry.PageSize(1), 1);
  EXPECT_EQ(*registry.PageSize(0), 1);
  v1::ListSessionsRequest request;
  request.set_page_size(1000);
  std::vector<int> page_sizes;
  std::vector<std::string> run_ids;
  for (int pages = 0; pages < 10; ++pages) {
    absl::StatusOr<v1::ListSessionsResponse> page = registry.List("acme", request);
    ASSERT_TRUE(page.ok()) << page.status();
    page_sizes.push_back(page->sessions_size());
    for (const v1::Session& s : page->sessions()) run_ids.push_back(s.run_id());
    if (page->next_page_token().empty()) break;
    request.set_page_token(page->next_page_token());
  }
  EXPECT_EQ(page_sizes, (std::vector<int>{2, 2, 1}));
  EXPECT_EQ(run_ids, (std::vector<std::string>{"run-4", "run-3", "run-2", "run-1", "run-0"}));  // newest first
}

TEST(SessionRegistryTest, SweepExpiresIdleSessionsAndForgetsOldClosedOnes) {
  RegistryOptions options;
  options.idle_timeout = absl::Minutes(30);
  options.closed_retention = absl::Hours(24);
  SessionRegistry registry(options, {});
  std::shared_ptr<Session> idle = MustCreate(registry, "acme", "idle", kT0).session;
  std::shared_ptr<Session> busy = MustCreate(registry, "acme", "busy", kT0).session;
  // `busy` has activity at +20 min (a stream attaching).
  class NullSink : public StreamSink {
   public:
    void Send(v1::StreamResponse) override {}
    void End(absl::Status) override {}
  } sink;
  v1::Attach attach;
  attach.set_has_received_outputs(true);
  attach.set_received_outputs_through(-1);
  ASSERT_TRUE(busy->Attach(attach, &sink, Caller{}, kT0 + absl::Minutes(20)).ok());

  EXPECT_TRUE(registry.Sweep(kT0 + absl::Minutes(30)).empty()) << "exactly the timeout is not past it";
  const std::vector<std::shared_ptr<Session>> expired = registry.Sweep(kT0 + absl::Minutes(31));
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0], idle);
  const v1::RunSummary summary = idle->Summary();
  EXPECT_EQ(summary.session().state(), v1::SESSION_STATE_EXPIRED);
  EXPECT_EQ(summary.close_reason(), "idle for 31m");
  EXPECT_TRUE(busy->open());
  // Kept through the retention, with its run id taken...
  const absl::Time closed_at = kT0 + absl::Minutes(31);
  EXPECT_TRUE(registry.Sweep(closed_at + absl::Hours(24)).size() <= 1);  // busy expires here
  EXPECT_TRUE(registry.Find("acme", idle->session_id()).ok());
  EXPECT_FALSE(MustCreate(registry, "acme", "idle", closed_at + absl::Hours(24)).created);
  // ... then forgotten, and the run id is free again.
  registry.Sweep(closed_at + absl::Hours(24) + absl::Seconds(1));
  EXPECT_EQ(registry.Find("acme", idle->session_id()).status().code(), absl::StatusCode::kNotFound);
  const SessionRegistry::CreateResult reused = MustCreate(registry, "acme", "idle", closed_at + absl::Hours(25));
  EXPECT_TRUE(reused.created);
  EXPECT_NE(reused.session->session_id(), idle->session_id());
}

TEST(SessionRegistryTest, WithAnArchiveAClosedRunIsForgottenOnlyOnceTheArchiveHoldsIt) {
  RegistryOptions options;
  options.closed_retention = absl::Hours(1);
  options.forget_only_archived = true;
  SessionRegistry registry(options, {});
  std::shared_ptr<Session> run = MustCreate(registry, "acme", "r1", kT0).session;
  ASSERT_TRUE(registry.Close("acme", run->session_id(), "done", kT0).ok());
  registry.Sweep(kT0 + absl::Hours(48));
  EXPECT_TRUE(registry.Find("acme", run->session_id()).ok()) << "forgotten while only memory held it";
  run->MarkArchived();
  registry.Sweep(kT0 + absl::Minutes(30));
  EXPECT_TRUE(registry.Find("acme", run->session_id()).ok()) << "archived, but its retention has not passed";
  registry.Sweep(kT0 + absl::Hours(48));
  EXPECT_EQ(registry.Find("acme", run->session_id()).status().code(), absl::StatusCode::kNotFound);
}

TEST(SessionRegistryTest, DrainingRefusesNewSessionsAndAbandonAllClosesTheOpenOnes) {
  SessionRegistry registry({}, {});
  std::shared_ptr<Session> open = MustCreate(registry, "acme", "a").session;
  std::shared_ptr<Session> closed = MustCreate(registry, "acme", "b").session;
  ASSERT_TRUE(registry.Close("acme", closed->session_id(), "done", kT0).ok());
  EXPECT_FALSE(registry.draining());
  registry.StartDraining(kT0 + absl::Minutes(1));
  EXPECT_TRUE(registry.draining());
  absl::StatusOr<SessionRegistry::CreateResult> refused = registry.Create("acme", {}, Request("c"), kT0);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kUnavailable);
  const std::vector<std::shared_ptr<Session>> abandoned = registry.AbandonAll(kT0 + absl::Minutes(2));
  ASSERT_EQ(abandoned.size(), 1u);
  EXPECT_EQ(abandoned[0], open);
  EXPECT_EQ(open->Summary().session().state(), v1::SESSION_STATE_ABANDONED);
  EXPECT_EQ(closed->Summary().session().state(), v1::SESSION_STATE_CLOSED);
  EXPECT_EQ(registry.open_sessions(), 0);
  int seen = 0;
  registry.ForEach([&seen](const std::shared_ptr<Session>&) { ++seen; });
  EXPECT_EQ(seen, 2);
}

TEST(SessionRegistryTest, CloseReasonIsBounded) {
  SessionRegistry registry({}, {});
  const std::string id = MustCreate(registry, "acme", "a").session->session_id();
  absl::StatusOr<v1::RunSummary> summary = registry.Close("acme", id, std::string(300, 'x'), kT0);
  EXPECT_EQ(summary.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(summary.status().message(), HasSubstr("max_string_length"));
  summary = registry.Close("acme", id, "done", kT0);
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ(summary->close_reason(), "done");
  // Closing again returns the same summary.
  EXPECT_EQ(registry.Close("acme", id, "other", kT0)->SerializeAsString(), summary->SerializeAsString());
}

}  // namespace
}  // namespace hotfire::server
