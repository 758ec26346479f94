#include "hotfire/protocol/status_reason.h"

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/strings/cord.h"
#include "gtest/gtest.h"

namespace hotfire::protocol {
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

// The strings on the wire, typed here from docs/service.md: a change to either is a protocol
// change that old clients and servers would not understand.
TEST(StatusReasonTest, TheWireSpellingsAreTheDocumentedOnes) {
  EXPECT_STREQ(kReasonTrailer, "hotfire-reason");
  EXPECT_STREQ(kSessionLost, "session-lost");
}

// Another message and another code keep the reason (a copy carries every payload).
TEST(StatusReasonTest, AReasonSurvivesReplacingTheStatusOnTop) {
  absl::Status lost = SessionLostError("session s-9 is lost");
  lost.SetPayload("type.example/other", absl::Cord("x"));
  const absl::Status again = WithReason(lost, kSessionLost);
  EXPECT_EQ(again.message(), "session s-9 is lost");
  EXPECT_EQ(again.GetPayload("type.example/other").value_or(absl::Cord("")), "x");
  EXPECT_TRUE(IsSessionLost(again));
}

struct TrailerCase {
  std::string test_name;
  std::string value;     // the trailer's value as received
  std::string expected;  // the reason it names ("" for none)
};

class ParseReasonTrailerTest : public ::testing::TestWithParam<TrailerCase> {};

TEST_P(ParseReasonTrailerTest, NamesAReasonOnlyForAShortLowercaseWord) {
  const TrailerCase& c = GetParam();
  EXPECT_EQ(ParseReasonTrailer(c.value), c.expected);
}

INSTANTIATE_TEST_SUITE_P(
    Trailers, ParseReasonTrailerTest,
    ::testing::Values(TrailerCase{"SessionLost", "session-lost", "session-lost"},
                      TrailerCase{"AnotherReason", "not-durable-2", "not-durable-2"},
                      TrailerCase{"SixtyFourCharacters", std::string(64, 'a'), std::string(64, 'a')},
                      TrailerCase{"SixtyFiveCharacters", std::string(65, 'a'), ""},
                      TrailerCase{"Empty", "", ""},
                      TrailerCase{"UpperCase", "Session-Lost", ""},
                      TrailerCase{"Space", "session lost", ""},
                      TrailerCase{"TrailingNewline", "session-lost\n", ""},
                      TrailerCase{"NulInside", std::string("session-lost\0x", 14), ""},
                      TrailerCase{"Underscore", "session_lost", ""},
                      TrailerCase{"Utf8", "sessi\xc3\xb6n", ""}),
    [](const auto& info) { return info.param.test_name; });

// What the client does with a received trailer: the status carries the parsed reason.
TEST(ParseReasonTrailerTest, AParsedTrailerMakesTheStatusSessionLost) {
  const absl::Status received = absl::AbortedError("session s-1 is lost");
  const std::string_view reason = ParseReasonTrailer("session-lost");
  EXPECT_TRUE(IsSessionLost(WithReason(received, reason)));
  EXPECT_FALSE(IsSessionLost(WithReason(received, ParseReasonTrailer("SESSION-LOST"))));
}

}  // namespace
}  // namespace hotfire::protocol
