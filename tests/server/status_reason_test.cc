#include "hotfire/server/status_reason.h"

#include "absl/status/status.h"
#include "gtest/gtest.h"

namespace hotfire::server {
namespace {

TEST(StatusReasonTest, AReasonTravelsWithTheStatusAndNamesOnlyWhatWasAttached) {
  const absl::Status plain = absl::UnavailableError("server down");
  EXPECT_EQ(StatusReason(plain), "");
  EXPECT_FALSE(IsSessionLost(plain));
  const absl::Status reasoned = WithReason(absl::NotFoundError("x"), "some-reason");
  EXPECT_EQ(reasoned.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(reasoned.message(), "x");
  EXPECT_EQ(StatusReason(reasoned), "some-reason");
  // Copies keep it.
  const absl::Status copy = reasoned;
  EXPECT_EQ(StatusReason(copy), "some-reason");
}

// ABORTED ("retry at a higher level": a new session for the run), not UNAVAILABLE, which every
// gRPC client would answer by retrying the same call.
TEST(StatusReasonTest, SessionLostIsAbortedWithTheReasonAndNeedsBoth) {
  const absl::Status lost = SessionLostError("session s-1 is lost");
  EXPECT_EQ(lost.code(), absl::StatusCode::kAborted);
  EXPECT_EQ(lost.message(), "session s-1 is lost");
  EXPECT_EQ(StatusReason(lost), "session-lost");
  EXPECT_TRUE(IsSessionLost(lost));
  // The reason on another code is not "session lost" (a client would not restart a run on it).
  EXPECT_FALSE(IsSessionLost(WithReason(absl::NotFoundError("n"), kSessionLost)));
  EXPECT_FALSE(IsSessionLost(WithReason(absl::UnavailableError("u"), kSessionLost)));
  EXPECT_FALSE(IsSessionLost(WithReason(absl::AbortedError("taken over"), "other")));
  EXPECT_FALSE(IsSessionLost(absl::AbortedError("taken over")));
}

TEST(StatusReasonTest, AnOkStatusTakesNoReason) {
  const absl::Status ok = WithReason(absl::OkStatus(), kSessionLost);
  EXPECT_TRUE(ok.ok());
  EXPECT_EQ(StatusReason(ok), "");
}

}  // namespace
}  // namespace hotfire::server
