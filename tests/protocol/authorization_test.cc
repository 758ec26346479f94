#include "hotfire/protocol/authorization.h"

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::protocol {
namespace {

using ::testing::StartsWith;

TEST(BearerAuthorizationTest, IsTheSchemeOneSpaceAndTheToken) {
  EXPECT_STREQ(kAuthorizationMetadata, "authorization");
  EXPECT_EQ(BearerAuthorization("abc"), "Bearer abc");
  EXPECT_EQ(BearerAuthorization("a-b_c.d~e+f/g="), "Bearer a-b_c.d~e+f/g=");
}

// What the client writes, the server reads back unchanged.
TEST(BearerAuthorizationTest, RoundTripsThroughBearerToken) {
  for (const std::string_view token : {"x", "example-loopback-only-writer", "a-b_c.d~e+f/g="}) {
    const std::string value = BearerAuthorization(token);
    const absl::StatusOr<std::string_view> read = BearerToken(value);
    ASSERT_TRUE(read.ok()) << read.status();
    EXPECT_EQ(*read, token);
  }
}

struct BearerCase {
  std::string test_name;
  std::string authorization;
  bool ok;
  std::string token;  // when ok
};

class BearerTokenTest : public ::testing::TestWithParam<BearerCase> {};

TEST_P(BearerTokenTest, ExtractsTheTokenOrIsUnauthenticated) {
  const BearerCase& c = GetParam();
  absl::StatusOr<std::string_view> token = BearerToken(c.authorization);
  if (c.ok) {
    ASSERT_TRUE(token.ok()) << token.status();
    EXPECT_EQ(*token, c.token);
    // A view into the header value, not a copy.
    EXPECT_EQ(token->data(), c.authorization.data() + c.authorization.size() - token->size());
  } else {
    ASSERT_FALSE(token.ok()) << "got token \"" << *token << "\"";
    EXPECT_EQ(token.status().code(), absl::StatusCode::kUnauthenticated);
    EXPECT_THAT(std::string(token.status().message()), StartsWith("authorization: "));
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BearerTokenTest,
    ::testing::Values(BearerCase{"Canonical", "Bearer abc", true, "abc"},
                      BearerCase{"LowercaseScheme", "bearer abc", true, "abc"},
                      BearerCase{"UppercaseScheme", "BEARER abc", true, "abc"},
                      BearerCase{"TokenWithPunctuation", "Bearer a-b_c.d~e+f/g=", true, "a-b_c.d~e+f/g="},
                      BearerCase{"BasicScheme", "Basic abc", false, ""},
                      BearerCase{"SchemeOnly", "Bearer", false, ""},
                      BearerCase{"SchemeAndSpaceOnly", "Bearer ", false, ""},
                      BearerCase{"TwoSpaces", "Bearer  abc", false, ""},
                      BearerCase{"TrailingSpace", "Bearer abc ", false, ""},
                      BearerCase{"SpaceInsideToken", "Bearer a bc", false, ""},
                      BearerCase{"TabSeparator", "Bearer\tabc", false, ""},
                      BearerCase{"LeadingSpace", " Bearer abc", false, ""},
                      BearerCase{"NoSeparator", "Bearerabc", false, ""},
                      BearerCase{"TokenOnly", "abc", false, ""},
                      BearerCase{"NonAsciiToken", "Bearer ab\xc3\xa9", false, ""},
                      BearerCase{"Empty", "", false, ""}),
    [](const auto& info) { return info.param.test_name; });

}  // namespace
}  // namespace hotfire::protocol
