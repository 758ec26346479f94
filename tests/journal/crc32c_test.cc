#include "hotfire/journal/crc32c.h"

#include <cstdint>
#include <random>
#include <string>
#include <string_view>

#include "gtest/gtest.h"

namespace hotfire::journal {
namespace {

// The definition, one bit at a time (no table): reflected, polynomial 0x82F63B78, initial and
// final value 0xFFFFFFFF. An independent reference for the table-driven code.
uint32_t BitwiseCrc32c(std::string_view data) {
  uint32_t r = 0xFFFFFFFFu;
  for (const char c : data) {
    r ^= static_cast<unsigned char>(c);
    for (int bit = 0; bit < 8; ++bit) r = (r & 1u) ? (r >> 1) ^ 0x82F63B78u : r >> 1;
  }
  return ~r;
}

TEST(Crc32cTest, MatchesThePublishedCheckValue) {
  EXPECT_EQ(Crc32c("123456789"), 0xE3069283u);
  EXPECT_EQ(BitwiseCrc32c("123456789"), 0xE3069283u);
}

TEST(Crc32cTest, OfNothingIsZero) { EXPECT_EQ(Crc32c(""), 0u); }

// RFC 3720 (iSCSI), section B.4, the CRC-32C examples (listed there as bytes, little-endian).
TEST(Crc32cTest, MatchesTheRfc3720Examples) {
  std::string zeros(32, '\0'), ones(32, '\xff'), ascending(32, '\0'), descending(32, '\0');
  for (int i = 0; i < 32; ++i) {
    ascending[i] = static_cast<char>(i);
    descending[i] = static_cast<char>(31 - i);
  }
  EXPECT_EQ(Crc32c(zeros), 0x8A9136AAu);
  EXPECT_EQ(Crc32c(ones), 0x62A8AB43u);
  EXPECT_EQ(Crc32c(ascending), 0x46DD794Eu);
  EXPECT_EQ(Crc32c(descending), 0x113FDB5Cu);
}

TEST(Crc32cTest, ExtendingEqualsComputingOverTheConcatenation) {
  const std::string a = "hello, ", b = "session log";
  EXPECT_EQ(Crc32cExtend(Crc32c(a), b), Crc32c(a + b));
  EXPECT_EQ(Crc32cExtend(0, b), Crc32c(b));
  EXPECT_EQ(Crc32cExtend(Crc32c(a), ""), Crc32c(a));
}

class Crc32cRandomTest : public ::testing::TestWithParam<int> {};

TEST_P(Crc32cRandomTest, MatchesTheBitwiseDefinitionAndExtendsAtEverySplit) {
  std::mt19937 rng(static_cast<uint32_t>(GetParam()));
  std::string data(static_cast<size_t>(GetParam()), '\0');
  for (char& c : data) c = static_cast<char>(rng());
  const uint32_t whole = Crc32c(data);
  EXPECT_EQ(whole, BitwiseCrc32c(data));
  for (size_t split = 0; split <= data.size(); ++split) {
    const std::string_view view(data);
    ASSERT_EQ(Crc32cExtend(Crc32c(view.substr(0, split)), view.substr(split)), whole) << "split " << split;
  }
}

INSTANTIATE_TEST_SUITE_P(Lengths, Crc32cRandomTest, ::testing::Values(1, 2, 3, 7, 8, 9, 63, 64, 65, 1000));

// Whichever path Crc32cExtend takes on this machine (the crc32 instruction or the table), it
// agrees with the table at every length and alignment, extending any CRC.
TEST(Crc32cTest, TheFastPathEqualsTheTableAtEveryLengthAndAlignment) {
  std::string bytes(300, '\0');
  uint32_t x = 12345;
  for (char& c : bytes) c = static_cast<char>((x = x * 1103515245u + 12345u) >> 24);
  for (size_t offset = 0; offset < 9; ++offset) {
    for (size_t length = 0; offset + length <= 260; ++length) {
      const std::string_view data(bytes.data() + offset, length);
      ASSERT_EQ(Crc32cExtend(0xDEADBEEFu, data), Crc32cExtendPortable(0xDEADBEEFu, data)) << offset << " " << length;
    }
  }
  EXPECT_EQ(Crc32cExtendPortable(0, "123456789"), 0xE3069283u);
}

TEST(Crc32cTest, MaskIsTheLevelDbRotationPlusConstantAndUnmaskUndoesIt) {
  // By hand: 0 rotated is 0, + 0xa282ead8; 1 rotated right by 15 is 1 << 17 = 0x20000.
  EXPECT_EQ(MaskCrc(0u), 0xA282EAD8u);
  EXPECT_EQ(MaskCrc(1u), 0x20000u + 0xA282EAD8u);
  EXPECT_EQ(MaskCrc(0x8000u), 0x1u + 0xA282EAD8u);
  for (const uint32_t crc : {0u, 1u, 0xE3069283u, 0xFFFFFFFFu, 0x5D7C1515u}) {
    EXPECT_EQ(UnmaskCrc(MaskCrc(crc)), crc);
    EXPECT_NE(MaskCrc(crc), crc);
  }
}

}  // namespace
}  // namespace hotfire::journal
