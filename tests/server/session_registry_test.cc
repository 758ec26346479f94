#include "hotfire/server/session_registry.h"

#include <atomic>
#include <limits>
#include <memory>
#include <optional>
#include <ostream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/protocol/status_reason.h"
#include "support/passthrough_run.h"

namespace hotfire::server {
namespace {

using ::hotfire::protocol::IsSessionLost;
using ::hotfire::protocol::StatusReason;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;

const absl::Time kT0 = absl::FromUnixSeconds(1'700'000'000);

// A small run: one channel, one passthrough detector.
v1::CreateSessionRequest Request(const std::string& run_id, int detectors = 1) {
  v1::CreateSessionRequest request = hotfire::testing::PassthroughRunRequest(run_id, detectors);
  request.mutable_record()->set_bench("bench");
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
  EXPECT_EQ(over.status().message(), "open sessions: tenant 'acme' has 3 open, the limit is 3 (max_open_sessions)");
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

// Builds that wait, inside the session factory, until every create of a race has either been
// refused or reached a build: so the race is real on every run, whatever the scheduler does. If
// admitted creates did not hold their place while building, more of them would reach the
// factory than the quota admits, and all would succeed.
class HeldBuilds {
 public:
  explicit HeldBuilds(int creates) : creates_(creates) {}
  RegistryOptions::SessionFactory Factory() {
    return [this](std::string id, std::string tenant, const v1::CreateSessionRequest& request,
                  const SessionLimits& limits, absl::Time now) {
      absl::MutexLock lock(&mu_);
      ++building_;
      mu_.Await(absl::Condition(+[](HeldBuilds* h) { return h->building_ + h->refused_ == h->creates_; }, this));
      return Session::Create(std::move(id), std::move(tenant), request, limits, now);
    };
  }
  void Refused() {
    absl::MutexLock lock(&mu_);
    ++refused_;
  }

 private:
  const int creates_;
  absl::Mutex mu_;
  int building_ = 0;
  int refused_ = 0;
};

// One quota that admits exactly `admits` of the race's creates, and the refusal it must give.
struct QuotaRace {
  std::string name;
  int admits;
  int32_t max_sessions_total;
  TenantAllowance allowance;
  bool one_tenant_per_create;
  std::string refusal;  // with `admits` creates reserved and none yet open
};

void PrintTo(const QuotaRace& race, std::ostream* os) { *os << race.name; }

class SessionRegistryQuotaRaceTest : public ::testing::TestWithParam<QuotaRace> {};

TEST_P(SessionRegistryQuotaRaceTest, ExactlyTheQuotaOfManyConcurrentCreatesSucceedsEveryTime) {
  const QuotaRace& race = GetParam();
  constexpr int kCreates = 12;
  for (int round = 0; round < 20; ++round) {
    HeldBuilds held(kCreates);
    RegistryOptions options;
    options.max_sessions_total = race.max_sessions_total;
    options.session_factory = held.Factory();
    SessionRegistry registry(options, {});
    std::atomic<int> created{0};
    std::vector<std::string> refusals(kCreates);
    std::vector<std::thread> threads;
    for (int i = 0; i < kCreates; ++i) {
      threads.emplace_back([&, i] {
        const std::string tenant = race.one_tenant_per_create ? absl::StrCat("t", i) : "acme";
        absl::StatusOr<SessionRegistry::CreateResult> result =
            registry.Create(tenant, race.allowance, Request(absl::StrCat("race-", i)), kT0);
        if (result.ok()) {
          ++created;
          return;
        }
        refusals[i] = absl::StrCat(absl::StatusCodeToString(result.status().code()), ": ", result.status().message());
        held.Refused();
      });
    }
    for (std::thread& t : threads) t.join();
    ASSERT_EQ(created.load(), race.admits) << "round " << round;
    EXPECT_EQ(registry.open_sessions(), race.admits);
    EXPECT_EQ(registry.creates_building(), 0);
    int refused = 0;
    for (const std::string& refusal : refusals) {
      if (refusal.empty()) continue;
      ++refused;
      EXPECT_EQ(refusal, "RESOURCE_EXHAUSTED: " + race.refusal) << "round " << round;
    }
    EXPECT_EQ(refused, kCreates - race.admits);
  }
}

TenantAllowance Allowance(int32_t open_sessions, double samples_per_second) {
  TenantAllowance allowance;
  allowance.max_open_sessions = open_sessions;
  allowance.max_samples_per_second = samples_per_second;
  return allowance;
}

INSTANTIATE_TEST_SUITE_P(
    EveryQuota, SessionRegistryQuotaRaceTest,
    ::testing::Values(
        QuotaRace{"TenantOpenSessions", 3, 10'000, Allowance(3, 1e9), false,
                  "open sessions: tenant 'acme' has 0 open and 3 being created, the limit is 3 (max_open_sessions)"},
        QuotaRace{"ServerOpenSessions", 2, 2, Allowance(100, 1e9), true,
                  "open sessions: the server has 0 open and 2 being created, the limit is 2 (max_sessions_total)"},
        // Two of the 1 kHz runs (the default rate) fit in 2500 samples per second, a third does not.
        QuotaRace{"TenantSamplesPerSecond", 2, 10'000, Allowance(100, 2500), false,
                  "samples per second: tenant 'acme' has 0 declared by its open sessions and 2000 by sessions being "
                  "created, this run declares 1000, the limit is 2500 (max_samples_per_second)"}),
    [](const ::testing::TestParamInfo<QuotaRace>& info) { return info.param.name; });

TEST(SessionRegistryTest, TheSampleRateAllowanceCountsTheOpenSessionsDeclaredRates) {
  SessionRegistry registry({}, {});
  const TenantAllowance allowance = Allowance(100, 2500);
  ASSERT_TRUE(registry.Create("acme", allowance, Request("a"), kT0).ok());
  ASSERT_TRUE(registry.Create("acme", allowance, Request("b"), kT0).ok());
  absl::StatusOr<SessionRegistry::CreateResult> over = registry.Create("acme", allowance, Request("c"), kT0);
  EXPECT_EQ(over.status(), absl::ResourceExhaustedError(
                               "samples per second: tenant 'acme' has 2000 declared by its open sessions, this run "
                               "declares 1000, the limit is 2500 (max_samples_per_second)"));
  EXPECT_TRUE(registry.Create("acme", allowance, Request("a"), kT0).ok()) << "an existing run is not a new load";
  EXPECT_TRUE(registry.Create("other", allowance, Request("c"), kT0).ok()) << "another tenant has its own allowance";
}

// A build held in the factory, and released by the test.
struct HeldBuild {
  absl::Notification entered;
  absl::Notification release;
  std::atomic<int> builds{0};
  std::atomic<int> failures_left{0};  // the first builds of the held run fail
  RegistryOptions::SessionFactory Factory(const std::string& held_run) {
    return [this, held_run](std::string id, std::string tenant, const v1::CreateSessionRequest& request,
                            const SessionLimits& limits, absl::Time now) -> absl::StatusOr<std::unique_ptr<Session>> {
      if (request.run_id() == held_run) {
        ++builds;
        if (!entered.HasBeenNotified()) entered.Notify();
        release.WaitForNotification();
        if (failures_left.fetch_sub(1) > 0) return absl::InternalError("the engine refused it");
      }
      return Session::Create(std::move(id), std::move(tenant), request, limits, now);
    };
  }
};

// While one create builds its session (RunMonitor::Create can take seconds), the registry's lock
// is free: if the build held it, the Find below would wait for the release that comes after it
// (the test would hang until ctest's timeout).
TEST(SessionRegistryTest, ABuildingCreateHoldsUpNoFindListOrOtherCreate) {
  HeldBuild held;
  RegistryOptions options;
  options.session_factory = held.Factory("slow");
  SessionRegistry registry(options, {});
  const std::string before = MustCreate(registry, "acme", "before").session->session_id();
  absl::StatusOr<SessionRegistry::CreateResult> slow;
  std::thread building([&] { slow = registry.Create("acme", {}, Request("slow"), kT0); });
  held.entered.WaitForNotification();

  EXPECT_TRUE(registry.Find("acme", before).ok());
  EXPECT_EQ(registry.List("acme", {})->sessions_size(), 1) << "a session being built is not listed yet";
  EXPECT_EQ(registry.open_sessions(), 1);
  EXPECT_EQ(registry.creates_building(), 1);
  EXPECT_TRUE(MustCreate(registry, "acme", "other").created);
  held.release.Notify();
  building.join();
  ASSERT_TRUE(slow.ok()) << slow.status();
  EXPECT_TRUE(slow->created);
  EXPECT_EQ(registry.List("acme", {})->sessions_size(), 3);
  EXPECT_EQ(registry.creates_building(), 0);
}

TEST(SessionRegistryTest, ACreateOfARunBeingBuiltWaitsAndGetsTheSameSession) {
  HeldBuild held;
  RegistryOptions options;
  options.session_factory = held.Factory("run");
  SessionRegistry registry(options, {});
  absl::StatusOr<SessionRegistry::CreateResult> first, retry;
  std::thread a([&] { first = registry.Create("acme", {}, Request("run"), kT0); });
  held.entered.WaitForNotification();
  std::thread b([&] { retry = registry.Create("acme", {}, Request("run"), kT0); });
  while (registry.creates_waiting() != 1) std::this_thread::yield();
  held.release.Notify();
  a.join();
  b.join();
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_TRUE(retry.ok()) << retry.status();
  EXPECT_TRUE(first->created);
  EXPECT_FALSE(retry->created);
  EXPECT_EQ(retry->session, first->session);
  EXPECT_EQ(held.builds.load(), 1);
}

TEST(SessionRegistryTest, AFailedBuildGivesItsPlaceBackAndAWaitingCreateBuildsItself) {
  HeldBuild held;
  held.failures_left = 1;
  RegistryOptions options;
  options.session_factory = held.Factory("run");
  SessionRegistry registry(options, {});
  const TenantAllowance one = Allowance(1, 1e9);  // room for one session only
  absl::StatusOr<SessionRegistry::CreateResult> first, retry;
  std::thread a([&] { first = registry.Create("acme", one, Request("run"), kT0); });
  held.entered.WaitForNotification();
  std::thread b([&] { retry = registry.Create("acme", one, Request("run"), kT0); });
  while (registry.creates_waiting() != 1) std::this_thread::yield();
  held.release.Notify();
  a.join();
  b.join();
  EXPECT_EQ(first.status(), absl::InternalError("the engine refused it"));
  ASSERT_TRUE(retry.ok()) << retry.status();
  EXPECT_TRUE(retry->created);
  EXPECT_EQ(held.builds.load(), 2);
  EXPECT_EQ(registry.open_sessions("acme"), 1);
}

TEST(SessionRegistryTest, ACreateBuiltWhileTheDrainBeganIsRefusedAndNeverListed) {
  HeldBuild held;
  RegistryOptions options;
  options.session_factory = held.Factory("late");
  SessionRegistry registry(options, {});
  absl::StatusOr<SessionRegistry::CreateResult> late;
  std::thread building([&] { late = registry.Create("acme", {}, Request("late"), kT0); });
  held.entered.WaitForNotification();
  registry.StartDraining(kT0 + absl::Minutes(1));
  held.release.Notify();
  building.join();
  EXPECT_EQ(late.status(), absl::UnavailableError("the server is draining; create the session elsewhere"));
  EXPECT_EQ(registry.open_sessions(), 0);
  EXPECT_EQ(registry.creates_building(), 0);
  v1::ListSessionsRequest all;
  all.set_include_closed(true);
  EXPECT_EQ(registry.List("acme", all)->sessions_size(), 0);
}

TEST(SessionRegistryTest, WatchersOverAllSessionsAreAdmittedUpToTheServersLimit) {
  RegistryOptions options;
  options.max_watchers_total = 2;
  SessionRegistry registry(options, {});
  EXPECT_TRUE(registry.AdmitWatcher().ok());
  EXPECT_TRUE(registry.AdmitWatcher().ok());
  EXPECT_EQ(registry.AdmitWatcher(),
            absl::ResourceExhaustedError("watchers: the server's limit of 2 is reached (max_watchers_total)"));
  registry.ReleaseWatcher();
  EXPECT_EQ(registry.watchers(), 1);
  EXPECT_TRUE(registry.AdmitWatcher().ok());
}

TEST(SessionRegistryTest, TheTenantsDetectorQuotaLowersTheServersLimit) {
  SessionRegistry registry({}, {});
  TenantAllowance allowance;
  allowance.max_detectors_per_session = 2;
  absl::StatusOr<SessionRegistry::CreateResult> result = registry.Create("acme", allowance, Request("run", 3), kT0);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(result.status().message(), "detectors: 3 exceeds the limit of 2 (max_detectors_per_session of tenant 'acme')");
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
  class DrainNotices : public StreamSink {
   public:
    void Send(v1::StreamResponse response) override {
      count += response.has_notice() && response.notice().kind() == v1::Notice::KIND_DRAINING;
    }
    void End(absl::Status) override {}
    int count = 0;
  } stream;
  v1::Attach attach;
  attach.set_has_received_outputs(true);
  attach.set_received_outputs_through(-1);
  ASSERT_TRUE(open->Attach(attach, &stream, Caller{}, kT0).ok());
  EXPECT_FALSE(registry.draining());
  registry.StartDraining(kT0 + absl::Minutes(1));
  EXPECT_TRUE(registry.draining());
  registry.StartDraining(kT0 + absl::Minutes(1));  // the lifecycle's and the service's: told once
  EXPECT_EQ(stream.count, 1);
  absl::StatusOr<SessionRegistry::CreateResult> refused = registry.Create("acme", {}, Request("c"), kT0);
  EXPECT_EQ(refused.status(), absl::UnavailableError("the server is draining; create the session elsewhere"));
  // A bench repeating the create of its run (a lost answer) still learns its session.
  absl::StatusOr<SessionRegistry::CreateResult> again = registry.Create("acme", {}, Request("a"), kT0);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->session, open);
  EXPECT_FALSE(again->created);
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
