#include "hotfire/journal/record_codec.h"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::journal {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

// The masked CRCs below were computed offline with a separate, bit-at-a-time CRC-32C in
// Python (reflected polynomial 0x82F63B78, checked against "123456789" -> 0xE3069283) and the
// mask ((c >> 15 | c << 17) + 0xa282ead8) mod 2^32:
//   CRC-32C(03 00 00 00 'a' 'b' 'c') = 0x551483f8, masked 0xaa739501 (stored 01 95 73 aa)
//   CRC-32C(03 00 00 00 'a' 'b' 'd') masked = 0x70a9ee95
//   CRC-32C(00 00 00 00)             = 0x48674bc7, masked 0x3a117ba6 (stored a6 7b 11 3a)
const std::string kAbcFrame("\x03\x00\x00\x00\x01\x95\x73\xaa" "abc", 11);
const std::string kEmptyFrame("\x00\x00\x00\x00\xa6\x7b\x11\x3a", 8);

std::string Header() { return std::string(kFileHeader); }

std::string LogOf(const std::vector<std::string>& payloads) {
  std::string log = Header();
  for (const std::string& p : payloads) AppendRecord(p, &log);
  return log;
}

TEST(RecordCodecTest, FileHeaderIsMagicThenVersionOne) {
  EXPECT_EQ(kFileHeader, std::string_view("HFLOG\0\0\1", 8));
  EXPECT_EQ(kFileHeader.size(), 8u);
}

TEST(RecordCodecTest, EncodesASmallRecordAsTheHandBuiltFrame) {
  EXPECT_EQ(EncodeRecord("abc"), kAbcFrame);
}

TEST(RecordCodecTest, EncodesAnEmptyPayloadAsLengthZeroAndTheCrcOfTheLength) {
  EXPECT_EQ(EncodeRecord(""), kEmptyFrame);
}

TEST(RecordCodecTest, AppendRecordAppendsTheSameFrame) {
  std::string out = "xy";
  AppendRecord("abc", &out);
  AppendRecord("", &out);
  EXPECT_EQ(out, "xy" + kAbcFrame + kEmptyFrame);
}

TEST(RecordCodecTest, DecodesTheHandBuiltLog) {
  const std::string file = Header() + kAbcFrame + kEmptyFrame;
  absl::StatusOr<DecodedLog> log = DecodeLog(file);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("abc", ""));
  EXPECT_EQ(log->good_bytes, 8 + 11 + 8);
  EXPECT_EQ(log->file_bytes, 27);
  EXPECT_EQ(log->tail_problem, "");
}

class RecordRoundTripTest : public ::testing::TestWithParam<size_t> {};

TEST_P(RecordRoundTripTest, DecodesWhatWasEncodedWithBinaryPayloads) {
  std::string payload(GetParam(), '\0');
  for (size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<char>((i * 131 + 7) & 0xFF);
  const std::vector<std::string> payloads = {payload, "", payload + "x", std::string(1, '\0')};
  const std::string file = LogOf(payloads);
  ASSERT_EQ(file.size(), 8 + 4 * 8 + 2 * GetParam() + 2);  // n, 0, n + 1 and 1 bytes
  absl::StatusOr<DecodedLog> log = DecodeLog(file);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_EQ(log->records, payloads);
  EXPECT_EQ(log->good_bytes, static_cast<int64_t>(file.size()));
  EXPECT_EQ(log->tail_problem, "");
}

INSTANTIATE_TEST_SUITE_P(PayloadSizes, RecordRoundTripTest, ::testing::Values(0, 1, 7, 8, 255, 256, 4096, 65537));

TEST(RecordCodecTest, EmptyInputIsAnEmptyCleanLog) {
  absl::StatusOr<DecodedLog> log = DecodeLog("");
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, IsEmpty());
  EXPECT_EQ(log->good_bytes, 0);
  EXPECT_EQ(log->file_bytes, 0);
  EXPECT_EQ(log->tail_problem, "");
}

TEST(RecordCodecTest, HeaderAloneIsAnEmptyCleanLog) {
  absl::StatusOr<DecodedLog> log = DecodeLog(kFileHeader);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, IsEmpty());
  EXPECT_EQ(log->good_bytes, 8);
  EXPECT_EQ(log->tail_problem, "");
}

// Three records: "" (frame 8 bytes, at 8), "hello" (13, at 16) and 300 bytes (308, at 29); the
// file is 337 bytes. Cut at every offset: what decodes is the records that end at or before
// the cut, good_bytes is the end of the last of them, and the problem names the torn part.
TEST(RecordCodecTest, TruncationAtEveryByteKeepsExactlyTheRecordsBeforeTheCut) {
  const std::vector<std::string> payloads = {"", "hello", std::string(300, 'z')};
  const std::string file = LogOf(payloads);
  const std::vector<int64_t> starts = {8, 16, 29};
  const std::vector<int64_t> ends = {16, 29, 337};
  ASSERT_EQ(file.size(), 337u);
  for (int64_t cut = 0; cut <= 337; ++cut) {
    SCOPED_TRACE(absl::StrCat("cut at ", cut));
    absl::StatusOr<DecodedLog> log = DecodeLog(std::string_view(file).substr(0, static_cast<size_t>(cut)));
    ASSERT_TRUE(log.ok()) << log.status();
    EXPECT_EQ(log->file_bytes, cut);
    if (cut < 8) {
      EXPECT_THAT(log->records, IsEmpty());
      EXPECT_EQ(log->good_bytes, 0);
      EXPECT_EQ(log->tail_problem, cut == 0 ? "" : absl::StrCat("torn file header: ", cut, " of 8 bytes"));
      continue;
    }
    size_t whole = 0;
    while (whole < ends.size() && ends[whole] <= cut) ++whole;
    EXPECT_EQ(log->records, std::vector<std::string>(payloads.begin(), payloads.begin() + whole));
    const int64_t boundary = whole == 0 ? 8 : ends[whole - 1];
    EXPECT_EQ(log->good_bytes, boundary);
    if (cut == boundary) {
      EXPECT_EQ(log->tail_problem, "");
      continue;
    }
    const int64_t start = starts[whole];
    const int64_t present = cut - start;
    const int64_t frame = ends[whole] - start;
    const std::string where = absl::StrCat("record ", whole, " at byte ", start, ": ");
    if (present < 8) {
      EXPECT_EQ(log->tail_problem, absl::StrCat(where, "torn frame header: ", present, " of 8 bytes"));
    } else {
      EXPECT_EQ(log->tail_problem, absl::StrCat(where, "torn record: ", present, " of ", frame, " bytes"));
    }
  }
}

// Any one damaged byte (each of two patterns) in a record ends the log just before that record.
TEST(RecordCodecTest, ADamagedByteInAnyRecordKeepsTheRecordsBeforeIt) {
  const std::vector<std::string> payloads = {"", "hello", std::string(300, 'z')};
  const std::string file = LogOf(payloads);
  const std::vector<int64_t> starts = {8, 16, 29};
  const std::vector<int64_t> ends = {16, 29, 337};
  for (const char pattern : {'\x01', '\xff'}) {
    for (size_t record = 0; record < payloads.size(); ++record) {
      for (int64_t at = starts[record]; at < ends[record]; ++at) {
        SCOPED_TRACE(absl::StrCat("byte ", at, " xor ", static_cast<int>(static_cast<unsigned char>(pattern))));
        std::string damaged = file;
        damaged[static_cast<size_t>(at)] ^= pattern;
        absl::StatusOr<DecodedLog> log = DecodeLog(damaged);
        ASSERT_TRUE(log.ok()) << log.status();
        EXPECT_EQ(log->records, std::vector<std::string>(payloads.begin(), payloads.begin() + record));
        EXPECT_EQ(log->good_bytes, starts[record]);
        EXPECT_THAT(log->tail_problem, HasSubstr(absl::StrCat("record ", record, " at byte ", starts[record], ": ")));
        if (at >= starts[record] + 4) {  // the CRC or the payload
          EXPECT_THAT(log->tail_problem, HasSubstr("checksum mismatch"));
        }
      }
    }
  }
}

TEST(RecordCodecTest, AChangedPayloadIsAChecksumMismatchWithBothCrcs) {
  std::string file = Header() + kAbcFrame;
  file.back() = 'd';  // "abd": its masked CRC is 0x70a9ee95 (computed offline, see the top)
  absl::StatusOr<DecodedLog> log = DecodeLog(file);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, IsEmpty());
  EXPECT_EQ(log->good_bytes, 8);
  EXPECT_EQ(log->tail_problem, "record 0 at byte 8: checksum mismatch (stored 0xaa739501, computed 0x70a9ee95)");
}

// A file extended with zeros (a power loss after the size reached the disk but not the data)
// is not read as a run of empty records: the all-zero frame fails its checksum.
TEST(RecordCodecTest, AZeroFilledTailIsAChecksumMismatchNotEmptyRecords) {
  const std::string file = Header() + kAbcFrame + std::string(4096, '\0');
  absl::StatusOr<DecodedLog> log = DecodeLog(file);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("abc"));
  EXPECT_EQ(log->good_bytes, 19);
  EXPECT_EQ(log->file_bytes, 19 + 4096);
  EXPECT_EQ(log->tail_problem, "record 1 at byte 19: checksum mismatch (stored 0x00000000, computed 0x3a117ba6)");
}

TEST(RecordCodecTest, ALengthAboveTheLimitIsCorruption) {
  // 0x04000001 = kMaxRecordBytes + 1, little-endian; then 8 bytes that would be the CRC and more.
  const std::string file = Header() + kAbcFrame + std::string("\x01\x00\x00\x04", 4) + std::string(100, 'q');
  absl::StatusOr<DecodedLog> log = DecodeLog(file);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, ElementsAre("abc"));
  EXPECT_EQ(log->good_bytes, 19);
  EXPECT_EQ(log->tail_problem, "record 1 at byte 19: length 67108865 is above the limit of 67108864 bytes");
}

TEST(RecordCodecTest, TheLargestLengthWithoutItsPayloadIsATornRecord) {
  // Length 0xffffffff would be above the limit; exactly the limit is allowed but absent here.
  const std::string file = Header() + std::string("\x00\x00\x00\x04", 4) + std::string(14, 'q');
  absl::StatusOr<DecodedLog> log = DecodeLog(file);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, IsEmpty());
  EXPECT_EQ(log->tail_problem, "record 0 at byte 8: torn record: 18 of 67108872 bytes");
  const std::string huge = Header() + std::string("\xff\xff\xff\xff", 4) + std::string(4, 'q');
  log = DecodeLog(huge);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_EQ(log->tail_problem, "record 0 at byte 8: length 4294967295 is above the limit of 67108864 bytes");
}

TEST(RecordCodecTest, AFileThatIsNotASessionLogIsDataLoss) {
  absl::StatusOr<DecodedLog> log = DecodeLog(std::string("HELLO\0\0\1", 8) + kAbcFrame);
  ASSERT_FALSE(log.ok());
  EXPECT_EQ(log.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(log.status().message(),
            "not a Hotfire session log: its first 8 bytes are 48 45 4c 4c 4f 00 00 01, expected "
            "48 46 4c 4f 47 00 00 01 (\"HFLOG\" then version 1)");
}

TEST(RecordCodecTest, AShortFileThatIsNotAHeaderPrefixIsDataLoss) {
  absl::StatusOr<DecodedLog> log = DecodeLog("abc");
  ASSERT_FALSE(log.ok());
  EXPECT_EQ(log.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(log.status().message(),
            "not a Hotfire session log: its first 3 bytes are 61 62 63, expected "
            "48 46 4c 4f 47 00 00 01 (\"HFLOG\" then version 1)");
}

TEST(RecordCodecTest, AnotherFormatVersionIsInvalidArgument) {
  absl::StatusOr<DecodedLog> log = DecodeLog(std::string("HFLOG\0\0\2", 8) + kAbcFrame);
  ASSERT_FALSE(log.ok());
  EXPECT_EQ(log.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(log.status().message(), "session log format version 2 is not supported (this build reads version 1)");
}

TEST(RecordCodecTest, APrefixOfTheHeaderIsATornHeaderNotAnError) {
  absl::StatusOr<DecodedLog> log = DecodeLog("HFL");
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(log->records, IsEmpty());
  EXPECT_EQ(log->good_bytes, 0);
  EXPECT_EQ(log->file_bytes, 3);
  EXPECT_EQ(log->tail_problem, "torn file header: 3 of 8 bytes");
}


TEST(RecordCodecTest, SealingAPayloadSerialisedInPlaceGivesTheFrameEncodeRecordGives) {
  for (const std::string& payload : {std::string(), std::string("abc"), std::string(70'000, '\x5a')}) {
    std::string out = "prefix";
    const size_t start = out.size();
    out.append(kFrameHeaderBytes, '\xff');  // any bytes: they are overwritten
    out.append(payload);
    SealRecord(start, &out);
    EXPECT_EQ(out.substr(0, start), "prefix");
    EXPECT_EQ(out.substr(start), EncodeRecord(payload)) << payload.size() << " bytes";
    // The CRC of a payload gathered from pieces is the CRC of the whole.
    const std::string encoded = EncodeRecord(payload);
    const uint32_t stored = static_cast<uint8_t>(encoded[4]) | static_cast<uint8_t>(encoded[5]) << 8 |
                            static_cast<uint8_t>(encoded[6]) << 16 | static_cast<uint32_t>(static_cast<uint8_t>(encoded[7])) << 24;
    const std::string_view whole(payload);
    EXPECT_EQ(MaskedFrameCrc(static_cast<uint32_t>(payload.size()), {whole.substr(0, whole.size() / 3), whole.substr(whole.size() / 3)}),
              stored);
  }
  EXPECT_EQ(EncodeRecord("abc"), std::string("\x03\x00\x00\x00\x01\x95\x73\xaa" "abc", 11));  // by hand, the doc's example
}

}  // namespace
}  // namespace hotfire::journal
