#include "hotfire/dashboard/browser_sessions.h"

#include <set>
#include <string>

#include "gtest/gtest.h"

namespace hotfire::dashboard {
namespace {

const absl::Time kT0 = absl::FromUnixSeconds(1'700'000'000);

TEST(BrowserSessionsTest, IdsAre32HexDigitsAndDistinct) {
  std::set<std::string> ids;
  for (int i = 0; i < 100; ++i) {
    absl::StatusOr<std::string> id = RandomSessionId();
    ASSERT_TRUE(id.ok());
    ASSERT_EQ(id->size(), 32u);
    EXPECT_EQ(id->find_first_not_of("0123456789abcdef"), std::string::npos);
    ids.insert(*id);
  }
  EXPECT_EQ(ids.size(), 100u);
}

TEST(BrowserSessionsTest, FindsALoginByItsIdWithTheTokenAndRole) {
  BrowserSessions logins(4, absl::Hours(1), absl::Hours(8));
  absl::StatusOr<BrowserSession> s = logins.Create("tok", "mascotte", "operator", kT0);
  ASSERT_TRUE(s.ok());
  std::optional<BrowserSession> found = logins.Find(s->id, kT0 + absl::Minutes(5));
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(found->token, "tok");
  EXPECT_EQ(found->tenant, "mascotte");
  EXPECT_EQ(found->role, "operator");
  EXPECT_FALSE(logins.Find("0123", kT0).has_value());
}

TEST(BrowserSessionsTest, ExpiresAfterTheIdleTimeoutButUseKeepsItAlive) {
  BrowserSessions logins(4, absl::Minutes(10), absl::Hours(8));
  const std::string id = logins.Create("t", "x", "viewer", kT0)->id;
  EXPECT_TRUE(logins.Find(id, kT0 + absl::Minutes(9)).has_value());   // touched at 9 min
  EXPECT_TRUE(logins.Find(id, kT0 + absl::Minutes(18)).has_value());  // 9 min after the last use
  EXPECT_FALSE(logins.Find(id, kT0 + absl::Minutes(29)).has_value()); // 11 min idle
  EXPECT_FALSE(logins.Contains(id));                                   // and removed
}

TEST(BrowserSessionsTest, ExpiresAfterTheMaximumLifetimeEvenWhenUsed) {
  BrowserSessions logins(4, absl::Minutes(10), absl::Minutes(30));
  const std::string id = logins.Create("t", "x", "viewer", kT0)->id;
  for (int m = 5; m <= 30; m += 5) EXPECT_TRUE(logins.Find(id, kT0 + absl::Minutes(m)).has_value()) << m;
  EXPECT_FALSE(logins.Find(id, kT0 + absl::Minutes(31)).has_value());
}

TEST(BrowserSessionsTest, AFullStoreLogsTheIdlestOut) {
  BrowserSessions logins(2, absl::Hours(1), absl::Hours(8));
  const std::string a = logins.Create("a", "x", "viewer", kT0)->id;
  const std::string b = logins.Create("b", "x", "viewer", kT0 + absl::Seconds(1))->id;
  ASSERT_TRUE(logins.Find(a, kT0 + absl::Seconds(2)).has_value());  // a used after b: b is idlest
  const std::string c = logins.Create("c", "x", "viewer", kT0 + absl::Seconds(3))->id;
  EXPECT_EQ(logins.size(), 2u);
  EXPECT_TRUE(logins.Contains(a));
  EXPECT_FALSE(logins.Contains(b));
  EXPECT_TRUE(logins.Contains(c));
}

TEST(BrowserSessionsTest, SweepDropsOnlyExpiredLogins) {
  BrowserSessions logins(8, absl::Minutes(10), absl::Hours(8));
  ASSERT_TRUE(logins.Create("old", "x", "viewer", kT0).ok());
  const std::string fresh = logins.Create("new", "x", "viewer", kT0 + absl::Minutes(8))->id;
  EXPECT_EQ(logins.Sweep(kT0 + absl::Minutes(12)), 1u);
  EXPECT_TRUE(logins.Contains(fresh));
  EXPECT_TRUE(logins.Remove(fresh));
  EXPECT_FALSE(logins.Remove(fresh));
  EXPECT_EQ(logins.size(), 0u);
}

}  // namespace
}  // namespace hotfire::dashboard
