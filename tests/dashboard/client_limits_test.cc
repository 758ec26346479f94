#include "hotfire/dashboard/client_limits.h"

#include <gtest/gtest.h>

namespace hotfire::dashboard {
namespace {

TEST(ClientLimitsTest, AdmitsConnectionsPerAddressUpToTheLimitAndCountsEachAddressApart) {
  ClientLimits limits({.max_connections_per_address = 3, .max_sse_per_address = 1, .max_sse = 10});
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(limits.AdmitConnection("10.0.0.1")) << i;
  EXPECT_FALSE(limits.AdmitConnection("10.0.0.1"));
  EXPECT_FALSE(limits.AdmitConnection("10.0.0.1"));
  EXPECT_TRUE(limits.AdmitConnection("10.0.0.2"));  // another address is not affected
  EXPECT_EQ(limits.Usage("10.0.0.1").connections, 3);
  EXPECT_EQ(limits.Usage("10.0.0.2").connections, 1);
  limits.ReleaseConnection("10.0.0.1");
  EXPECT_TRUE(limits.AdmitConnection("10.0.0.1"));  // a released slot is free again
  EXPECT_FALSE(limits.AdmitConnection("10.0.0.1"));
  const ClientLimits::Refusals refused = limits.TakeRefusals();
  EXPECT_EQ(refused.connections, 3u);
  EXPECT_EQ(refused.sse, 0u);
  EXPECT_EQ(refused.last_address, "10.0.0.1");
  EXPECT_EQ(limits.TakeRefusals().connections, 0u);  // taken: reset
}

TEST(ClientLimitsTest, ForgetsAnAddressOnceItHoldsNothing) {
  ClientLimits limits({.max_connections_per_address = 2, .max_sse_per_address = 1, .max_sse = 10});
  ASSERT_TRUE(limits.AdmitConnection("::1"));
  ASSERT_TRUE(limits.AcquireSse("::1").ok());
  limits.ReleaseConnection("::1");
  EXPECT_EQ(limits.Usage("::1").sse, 1);
  limits.ReleaseSse("::1");
  const ClientUsage usage = limits.Usage("::1");
  EXPECT_EQ(usage.connections, 0);
  EXPECT_EQ(usage.sse, 0);
  EXPECT_EQ(usage.sse_all, 0);
  limits.ReleaseConnection("never seen");  // a release of nothing changes nothing
  EXPECT_EQ(limits.Usage("never seen").connections, 0);
}

TEST(ClientLimitsTest, RefusesALiveViewOverThePerAddressLimitWithResourceExhaustedNamingTheFlag) {
  ClientLimits limits({.max_connections_per_address = 9, .max_sse_per_address = 2, .max_sse = 10});
  EXPECT_TRUE(limits.AcquireSse("192.168.1.7").ok());
  EXPECT_TRUE(limits.AcquireSse("192.168.1.7").ok());
  const absl::Status third = limits.AcquireSse("192.168.1.7");
  EXPECT_EQ(third.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(third.message(),
            "your address (192.168.1.7) already has 2 live views open (--max_sse_per_address); close a tab or "
            "window showing a run");
  EXPECT_TRUE(limits.AcquireSse("192.168.1.8").ok());
  EXPECT_EQ(limits.Usage("192.168.1.7").sse, 2);
  EXPECT_EQ(limits.Usage("192.168.1.7").sse_all, 3);
  EXPECT_EQ(limits.TakeRefusals().sse, 1u);
}

TEST(ClientLimitsTest, RefusesALiveViewOverTheTotalWithUnavailableAndFreesItOnRelease) {
  ClientLimits limits({.max_connections_per_address = 9, .max_sse_per_address = 2, .max_sse = 3});
  ASSERT_TRUE(limits.AcquireSse("a").ok());
  ASSERT_TRUE(limits.AcquireSse("b").ok());
  ASSERT_TRUE(limits.AcquireSse("c").ok());
  const absl::Status fourth = limits.AcquireSse("d");
  EXPECT_EQ(fourth.code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(fourth.message(), "the dashboard already serves 3 live views (--max_sse_clients); try again later");
  EXPECT_EQ(limits.Usage("d").sse, 0);  // the refused one holds nothing
  limits.ReleaseSse("b");
  EXPECT_TRUE(limits.AcquireSse("d").ok());
  EXPECT_EQ(limits.Usage("d").sse_all, 3);
}

TEST(ClientLimitsTest, ValidateNamesTheFlagsThatDoNotFit) {
  EXPECT_TRUE(ClientLimits::Validate({.max_connections_per_address = 16, .max_sse_per_address = 8, .max_sse = 32}).ok());
  const absl::Status equal = ClientLimits::Validate({.max_connections_per_address = 8, .max_sse_per_address = 8, .max_sse = 32});
  EXPECT_EQ(equal.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(equal.message(),
            "--max_connections_per_address (8) must be greater than --max_sse_per_address (8): an address holding all "
            "its live views must still be able to load the page");
  const absl::Status zero = ClientLimits::Validate({.max_connections_per_address = 4, .max_sse_per_address = 0, .max_sse = 32});
  EXPECT_EQ(zero.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(zero.message(),
            "--max_connections_per_address (4), --max_sse_per_address (0) and --max_sse_clients (32) must each be at "
            "least 1");
}

}  // namespace
}  // namespace hotfire::dashboard
