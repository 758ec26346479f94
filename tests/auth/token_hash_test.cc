#include "hotfire/auth/token_hash.h"

#include <string>
#include <string_view>

#include "gtest/gtest.h"

namespace hotfire::auth {
namespace {

// The vectors are those of FIPS 180-2, appendix B, typed from the standard.
TEST(HashTokenTest, EmptyStringGivesTheStandardDigest) {
  EXPECT_EQ(HashToken(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(HashTokenTest, AbcGivesTheFips180OneBlockDigest) {
  EXPECT_EQ(HashToken("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(HashTokenTest, TwoBlockMessageGivesTheFips180Digest) {
  EXPECT_EQ(HashToken("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(HashTokenTest, HashesOnlyTheViewsBytes) {
  const std::string buffer = "abcdef";
  EXPECT_EQ(HashToken(std::string_view(buffer.data(), 3)),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(HashTokenTest, MatchesAnExternallyComputedDigest) {
  // `printf %s alpha-writer | sha256sum`, the token of tests/server/tenants_test.cc's tenants.
  EXPECT_EQ(HashToken("alpha-writer"), "e9a982a72ff30b7db8d1535046a81e5fb3b8d1dcda8df9fc6abbc3a03a7ac518");
}

TEST(HashTokenTest, IsSixtyFourLowercaseHexDigits) {
  const std::string hash = HashToken("any token at all, with spaces and \xc3\xa9");
  ASSERT_EQ(hash.size(), kTokenHashLength);
  for (const char c : hash) EXPECT_TRUE((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')) << hash;
}

}  // namespace
}  // namespace hotfire::auth
