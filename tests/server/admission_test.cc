#include "hotfire/server/admission.h"

#include <cmath>
#include <limits>

#include "absl/status/status.h"
#include "gtest/gtest.h"

namespace hotfire::server {
namespace {

Admission::Demand Demand(const std::string& tenant, double samples_per_second = 1000, int32_t detectors = 1) {
  Admission::Demand demand;
  demand.tenant = tenant;
  demand.allowance.max_open_sessions = 3;
  demand.allowance.max_detectors_per_session = 4;
  demand.allowance.max_samples_per_second = 5000;
  demand.detectors = detectors;
  demand.samples_per_second = samples_per_second;
  return demand;
}

TEST(AdmissionTest, ReservationsCountAgainstTheTenantsOpenSessionsUntilReleased) {
  Admission admission(100, 10);
  const Admission::OpenLoad one_open{1, 1, 1000};
  absl::StatusOr<Admission::Reservation> a = admission.Reserve(Demand("acme"), one_open);
  absl::StatusOr<Admission::Reservation> b = admission.Reserve(Demand("acme"), one_open);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*a, 1u);
  EXPECT_EQ(*b, 2u);
  EXPECT_EQ(admission.reservations(), 2);
  // 1 open + 2 reserved = the tenant's 3.
  EXPECT_EQ(admission.Reserve(Demand("acme"), one_open).status(),
            absl::ResourceExhaustedError(
                "open sessions: tenant 'acme' has 1 open and 2 being created, the limit is 3 (max_open_sessions)"));
  EXPECT_TRUE(admission.Reserve(Demand("globex"), {1, 0, 0}).ok()) << "another tenant's quota is its own";
  admission.Release(*a);
  admission.Release(*a);  // again: ignored
  EXPECT_EQ(admission.reservations(), 2);
  EXPECT_TRUE(admission.Reserve(Demand("acme"), one_open).ok());
}

TEST(AdmissionTest, TheServersOpenSessionsCountEveryTenantsReservations) {
  Admission admission(4, 10);
  ASSERT_TRUE(admission.Reserve(Demand("a"), {2, 0, 0}).ok());
  EXPECT_EQ(admission.Reserve(Demand("b"), {3, 0, 0}).status(),
            absl::ResourceExhaustedError(
                "open sessions: the server has 3 open and 1 being created, the limit is 4 (max_sessions_total)"));
  EXPECT_EQ(admission.Reserve(Demand("b"), {4, 0, 0}).status().message(),
            "open sessions: the server has 4 open and 1 being created, the limit is 4 (max_sessions_total)");
}

TEST(AdmissionTest, DeclaredRatesOfOpenAndReservedSessionsAddUp) {
  Admission admission(100, 10);
  const auto demand = [](double rate) {
    Admission::Demand d = Demand("acme", rate);
    d.allowance.max_open_sessions = 10;  // the rate is the quota that binds here
    return d;
  };
  // Open: 2000 Hz. Reserved: 1500 Hz. 2000 + 1500 + 1500 = 5000 fits exactly; then 1 Hz more does not.
  ASSERT_TRUE(admission.Reserve(demand(1500), {1, 1, 2000}).ok());
  ASSERT_TRUE(admission.Reserve(demand(1500), {1, 1, 2000}).ok());
  EXPECT_EQ(admission.Reserve(demand(1), {1, 1, 2000}).status(),
            absl::ResourceExhaustedError("samples per second: tenant 'acme' has 2000 declared by its open sessions "
                                         "and 3000 by sessions being created, this run declares 1, the limit is "
                                         "5000 (max_samples_per_second)"));
  EXPECT_TRUE(admission.Reserve(Demand("globex", 5000), {1, 0, 0}).ok());
}

TEST(AdmissionTest, TheTenantsDetectorsPerSessionAreNamedAsItsQuota) {
  Admission admission(100, 10);
  EXPECT_EQ(admission.Reserve(Demand("acme", 1000, 5), {}).status(),
            absl::ResourceExhaustedError("detectors: 5 exceeds the limit of 4 (max_detectors_per_session of tenant 'acme')"));
  EXPECT_TRUE(admission.Reserve(Demand("acme", 1000, 4), {}).ok());
}

TEST(AdmissionTest, ARateThatWouldPoisonTheSumsIsInvalidArgument) {
  Admission admission(100, 10);
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity(), 0.0, -5.0}) {
    EXPECT_EQ(admission.Reserve(Demand("acme", bad), {}).status().code(), absl::StatusCode::kInvalidArgument) << bad;
  }
  EXPECT_EQ(admission.Reserve(Demand("acme", -5), {}).status().message(),
            "config.sample_rate_hz: must be finite and > 0, got -5");
  EXPECT_EQ(admission.reservations(), 0);
}

TEST(AdmissionTest, WatchersAreAdmittedUpToTheServersLimit) {
  Admission admission(100, 2);
  EXPECT_TRUE(admission.AdmitWatcher().ok());
  EXPECT_TRUE(admission.AdmitWatcher().ok());
  EXPECT_EQ(admission.AdmitWatcher(),
            absl::ResourceExhaustedError("watchers: the server's limit of 2 is reached (max_watchers_total)"));
  admission.ReleaseWatcher();
  EXPECT_EQ(admission.watchers(), 1);
  admission.ReleaseWatcher();
  admission.ReleaseWatcher();  // never below zero
  EXPECT_EQ(admission.watchers(), 0);
}

}  // namespace
}  // namespace hotfire::server
