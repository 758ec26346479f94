// The fuzzer's seed corpus (fuzz/corpus/journal, written by fuzz/make_journal_corpus.py with its
// own Python encoder of the format) decoded by the C++ decoder: a cross-check of the two
// implementations, and a guard that the committed seeds are what the script says they are.
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/journal/record_codec.h"

namespace hotfire::journal {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

const std::string kCorpus = std::string(HOTFIRE_SOURCE_DIR) + "/fuzz/corpus/journal";

std::string Seed(const std::string& name) {
  std::ifstream in(kCorpus + "/" + name, std::ios::binary);
  EXPECT_TRUE(in.good()) << kCorpus << "/" << name;
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

DecodedLog MustDecode(const std::string& name) {
  absl::StatusOr<DecodedLog> log = DecodeLog(Seed(name));
  EXPECT_TRUE(log.ok()) << name << ": " << log.status();
  return log.ok() ? *log : DecodedLog{};
}

std::string Bytes0To255() {
  std::string s(256, '\0');
  for (int i = 0; i < 256; ++i) s[i] = static_cast<char>(i);
  return s;
}

TEST(SeedCorpusTest, HoldsExactlyTheSeedsOfTheScript) {
  std::set<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(kCorpus)) names.insert(entry.path().filename());
  EXPECT_EQ(names, (std::set<std::string>{"checksum_mismatch", "empty", "header_only", "length_above_limit",
                                          "not_a_log", "one_record", "other_version", "three_records",
                                          "torn_frame_header", "torn_header", "torn_tail", "zero_tail"}));
}

TEST(SeedCorpusTest, GoodLogsDecodeToTheirRecords) {
  DecodedLog log = MustDecode("empty");
  EXPECT_THAT(log.records, IsEmpty());
  EXPECT_EQ(log.tail_problem, "");
  log = MustDecode("header_only");
  EXPECT_THAT(log.records, IsEmpty());
  EXPECT_EQ(log.good_bytes, 8);
  EXPECT_EQ(log.tail_problem, "");
  log = MustDecode("one_record");
  EXPECT_THAT(log.records, ElementsAre("abc"));
  EXPECT_EQ(log.good_bytes, 19);
  EXPECT_EQ(log.tail_problem, "");
  log = MustDecode("three_records");
  EXPECT_THAT(log.records, ElementsAre("", "hello", Bytes0To255()));
  EXPECT_EQ(log.good_bytes, 8 + 8 + 13 + 264);
  EXPECT_EQ(log.file_bytes, 293);
  EXPECT_EQ(log.tail_problem, "");
}

TEST(SeedCorpusTest, BadTailsKeepTheRecordsBeforeThem) {
  DecodedLog log = MustDecode("torn_header");
  EXPECT_EQ(log.tail_problem, "torn file header: 5 of 8 bytes");
  log = MustDecode("torn_tail");
  EXPECT_THAT(log.records, ElementsAre("", "hello", Bytes0To255()));
  EXPECT_EQ(log.good_bytes, 293);
  EXPECT_EQ(log.tail_problem, "record 3 at byte 293: torn record: 10 of 12 bytes");
  log = MustDecode("torn_frame_header");
  EXPECT_THAT(log.records, ElementsAre("abc"));
  EXPECT_EQ(log.tail_problem, "record 1 at byte 19: torn frame header: 5 of 8 bytes");
  log = MustDecode("checksum_mismatch");  // "abc" stored with its CRC, then changed to "abb"
  EXPECT_THAT(log.records, IsEmpty());
  EXPECT_EQ(log.good_bytes, 8);
  EXPECT_THAT(log.tail_problem, ::testing::StartsWith("record 0 at byte 8: checksum mismatch (stored 0xaa739501, "));
  log = MustDecode("zero_tail");
  EXPECT_THAT(log.records, ElementsAre("abc"));
  EXPECT_EQ(log.tail_problem, "record 1 at byte 19: checksum mismatch (stored 0x00000000, computed 0x3a117ba6)");
  log = MustDecode("length_above_limit");
  EXPECT_THAT(log.records, ElementsAre("abc"));
  EXPECT_EQ(log.tail_problem, "record 1 at byte 19: length 67108865 is above the limit of 67108864 bytes");
}

TEST(SeedCorpusTest, WrongHeadersAreErrors) {
  EXPECT_EQ(DecodeLog(Seed("other_version")).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeLog(Seed("not_a_log")).status().code(), absl::StatusCode::kDataLoss);
}

}  // namespace
}  // namespace hotfire::journal
