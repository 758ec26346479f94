#include "hotfire/dashboard/session_merge.h"

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"

namespace hotfire::dashboard {
namespace {

v1::Session MakeSession(const std::string& id, int64_t created_s, int32_t nanos = 0) {
  v1::Session s;
  s.set_session_id(id);
  s.mutable_create_time()->set_seconds(created_s);
  s.mutable_create_time()->set_nanos(nanos);
  return s;
}

std::vector<std::string> Ids(const MergedSessions& m) {
  std::vector<std::string> ids;
  for (const MergedSession& s : m.sessions) ids.push_back(std::to_string(s.backend) + ":" + s.session.session_id());
  return ids;
}

TEST(SessionMergeTest, InterleavesBackendsNewestFirst) {
  std::vector<BackendListing> listings;
  listings.push_back({0, "a:1", std::vector<v1::Session>{MakeSession("s-a2", 200), MakeSession("s-a1", 100)}});
  listings.push_back({1, "b:1", std::vector<v1::Session>{MakeSession("s-b2", 150, 5), MakeSession("s-b1", 150)}});
  const MergedSessions merged = MergeSessionLists(listings, 100);
  EXPECT_EQ(Ids(merged), (std::vector<std::string>{"0:s-a2", "1:s-b2", "1:s-b1", "0:s-a1"}));
  EXPECT_FALSE(merged.truncated);
  EXPECT_TRUE(merged.errors.empty());
}

TEST(SessionMergeTest, ListsASessionSeenThroughTwoBackendsOnceFromTheFirst) {
  std::vector<BackendListing> listings;
  // Given out of order: the backend index, not the listing's position, decides.
  listings.push_back({1, "proxy-b", std::vector<v1::Session>{MakeSession("s-x", 10)}});
  listings.push_back({0, "proxy-a", std::vector<v1::Session>{MakeSession("s-x", 10), MakeSession("s-y", 5)}});
  EXPECT_EQ(Ids(MergeSessionLists(listings, 100)), (std::vector<std::string>{"0:s-x", "0:s-y"}));
}

TEST(SessionMergeTest, ReportsAFailedBackendAndStillListsTheOthers) {
  std::vector<BackendListing> listings;
  listings.push_back({0, "10.0.0.1:50051", absl::UnavailableError("connection refused")});
  listings.push_back({1, "b", std::vector<v1::Session>{MakeSession("s-1", 1)}});
  const MergedSessions merged = MergeSessionLists(listings, 100);
  EXPECT_EQ(Ids(merged), (std::vector<std::string>{"1:s-1"}));
  EXPECT_EQ(merged.errors, (std::vector<std::string>{"10.0.0.1:50051: unreachable (connection refused)"}));
}

TEST(SessionMergeTest, SaysABackendWithoutAnArchiveHasNoneRatherThanThatItIsUnreachable) {
  std::vector<BackendListing> listings;
  listings.push_back({0, "a:1", absl::FailedPreconditionError("archived: this server keeps no run archive"),
                      /*archived=*/true});
  listings.push_back({1, "b:1", absl::DeadlineExceededError("deadline exceeded"), /*archived=*/true});
  listings.push_back({2, "c:1", std::vector<v1::Session>{MakeSession("s-1", 1)}, /*archived=*/true});
  const MergedSessions merged = MergeSessionLists(listings, 100);
  EXPECT_EQ(Ids(merged), (std::vector<std::string>{"2:s-1"}));
  EXPECT_EQ(merged.errors,
            (std::vector<std::string>{"a:1: keeps no run archive (hotfired runs without --data_dir)",
                                      "b:1: unreachable (deadline exceeded)"}));
}

TEST(SessionMergeTest, PassesOtherErrorsOnAsHotfiredWordedThem) {
  // FAILED_PRECONDITION means "no archive" only for an archive listing; elsewhere, and for any
  // other code, hotfired's message is the clearest text there is.
  EXPECT_EQ(ListingErrorText("a:1", absl::FailedPreconditionError("draining"), /*archived=*/false), "a:1: draining");
  EXPECT_EQ(ListingErrorText("a:1", absl::UnauthenticatedError("unknown token"), /*archived=*/true),
            "a:1: unknown token");
  EXPECT_EQ(ListingErrorText("a:1", absl::InvalidArgumentError("bench: too long"), /*archived=*/true),
            "a:1: bench: too long");
}

TEST(SessionMergeTest, ReportsTruncatedWhenABackendHadMoreThanItWasAskedFor) {
  std::vector<BackendListing> listings;
  listings.push_back({0, "a", std::vector<v1::Session>{MakeSession("s-1", 1)}, /*archived=*/true, /*truncated=*/true});
  listings.push_back({1, "b", std::vector<v1::Session>{MakeSession("s-2", 2)}, /*archived=*/true});
  const MergedSessions merged = MergeSessionLists(listings, 100);
  EXPECT_EQ(Ids(merged), (std::vector<std::string>{"1:s-2", "0:s-1"}));
  EXPECT_TRUE(merged.truncated);
}

TEST(SessionMergeTest, KeepsTheNewestWithinTheLimit) {
  std::vector<BackendListing> listings;
  listings.push_back({0, "a", std::vector<v1::Session>{MakeSession("s-1", 1), MakeSession("s-3", 3)}});
  listings.push_back({1, "b", std::vector<v1::Session>{MakeSession("s-2", 2)}});
  const MergedSessions merged = MergeSessionLists(listings, 2);
  EXPECT_EQ(Ids(merged), (std::vector<std::string>{"0:s-3", "1:s-2"}));
  EXPECT_TRUE(merged.truncated);
}

}  // namespace
}  // namespace hotfire::dashboard
