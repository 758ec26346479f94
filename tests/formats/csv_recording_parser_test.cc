#include "hotfire/formats/csv_recording_parser.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::formats {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

constexpr int64_t kS = 1'000'000'000;
// Midnight UTC, seconds since the epoch, by hand: 1970..2023 is 54 years with 13 leap days
// (1972..2020), 19723 days to 2024-01-01.
constexpr int64_t k20240115 = (19723 + 14) * 86400LL;              // + 14 days of January
constexpr int64_t k20240309 = (19723 + 31 + 29 + 8) * 86400LL;     // 2024 is a leap year
constexpr int64_t k20240715 = (19723 + 182 + 14) * 86400LL;        // Jan..Jun = 182 days
constexpr int64_t k20241027 = (19723 + 274 + 26) * 86400LL;        // Jan..Sep = 274 days

// What a parse gives: everything a caller can see, so two parses compare whole.
struct Parsed {
  std::vector<std::string> channel_names;
  std::vector<int64_t> time_ns;
  std::vector<std::vector<uint64_t>> column_bits;  // bit patterns: NaN == NaN, -0 != 0
  std::vector<std::string> warnings;
  int64_t last_row_line = 0;
  std::string error;  // "" when the parse succeeded
  bool operator==(const Parsed&) const = default;
};

void Drain(CsvRecordingParser& parser, Parsed* out) {
  SampleBlock block;
  parser.TakeRows(&block);
  if (out->column_bits.empty()) out->column_bits.resize(block.columns.size());
  out->time_ns.insert(out->time_ns.end(), block.time_ns.begin(), block.time_ns.end());
  for (size_t c = 0; c < block.columns.size(); ++c) {
    for (double v : block.columns[c]) out->column_bits[c].push_back(std::bit_cast<uint64_t>(v));
  }
}

// Feeds `pieces` in order, taking rows after each, then finishes.
Parsed ParsePieces(const std::vector<std::string_view>& pieces, const RecordingOptions& options = {}) {
  absl::StatusOr<CsvRecordingParser> parser = CsvRecordingParser::Create("t.csv", options);
  EXPECT_TRUE(parser.ok()) << parser.status();
  Parsed out;
  absl::Status status;
  for (std::string_view piece : pieces) {
    status = parser->Feed(piece);
    Drain(*parser, &out);
    if (!status.ok()) break;
  }
  if (status.ok()) status = parser->Finish();
  Drain(*parser, &out);
  out.channel_names = parser->channel_names();
  for (std::string& w : parser->TakeWarnings()) out.warnings.push_back(std::move(w));
  out.last_row_line = parser->last_row_line();
  if (!status.ok()) {
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
    out.error = std::string(status.message());
  }
  return out;
}

Parsed ParseWhole(std::string_view text, const RecordingOptions& options = {}) { return ParsePieces({text}, options); }

std::vector<uint64_t> Bits(std::initializer_list<double> values) {
  std::vector<uint64_t> bits;
  for (double v : values) bits.push_back(std::bit_cast<uint64_t>(v));
  return bits;
}

RecordingOptions Zone(std::string zone) {
  RecordingOptions options;
  options.timezone = std::move(zone);
  return options;
}

// Every dialect at once: a byte-order mark, quoted header names (one with doubled quotes, one
// across a line break), ';' with decimal commas and points, a quoted number, CRLF and LF, an
// empty line, a fraction with a comma, offsets and local times, no final line ending.
constexpr std::string_view kEveryDialect =
    "\xEF\xBB\xBF\"datetime\";\"p \"\"in\"\"\";\"q\n(bar)\"\r\n"
    "2024-01-15 10:00:00,5;1,5;\"2,25\"\r\n"
    "\n"
    "2024-01-15T10:00:01+01:00;-0,125;nan\n"
    "2024-01-15 09:00:02Z; 7 ;3.5\r\n"
    "2024-01-15 10:00:03;;\"\"";

TEST(CsvRecordingParserTest, ReadsEveryDialectWithHandWrittenValues) {
  const Parsed p = ParseWhole(kEveryDialect, Zone("Europe/Paris"));
  ASSERT_EQ(p.error, "");
  EXPECT_THAT(p.channel_names, ElementsAre("p \"in\"", "q\n(bar)"));
  // Europe/Paris is UTC+1 in January: 10:00 local is 09:00 UTC.
  const int64_t nine = (k20240115 + 9 * 3600) * kS;
  EXPECT_THAT(p.time_ns, ElementsAre(nine + kS / 2, nine + 1 * kS, nine + 2 * kS, nine + 3 * kS));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ASSERT_EQ(p.column_bits.size(), 2u);
  EXPECT_EQ(p.column_bits[0], Bits({1.5, -0.125, 7.0, nan}));
  EXPECT_EQ(p.column_bits[1], Bits({2.25, nan, 3.5, nan}));
  EXPECT_THAT(p.warnings, IsEmpty());  // a zone was given
  EXPECT_EQ(p.last_row_line, 7);        // the header spans lines 1-2, an empty line 4
}

TEST(CsvRecordingParserTest, EverySplitPointGivesTheSameRowsAsTheWholeText) {
  const Parsed whole = ParseWhole(kEveryDialect, Zone("Europe/Paris"));
  ASSERT_EQ(whole.error, "");
  for (size_t at = 0; at <= kEveryDialect.size(); ++at) {
    EXPECT_EQ(ParsePieces({kEveryDialect.substr(0, at), kEveryDialect.substr(at)}, Zone("Europe/Paris")), whole)
        << "split at " << at;
  }
  std::vector<std::string_view> bytes;
  for (size_t i = 0; i < kEveryDialect.size(); ++i) bytes.push_back(kEveryDialect.substr(i, 1));
  EXPECT_EQ(ParsePieces(bytes, Zone("Europe/Paris")), whole);
}

TEST(CsvRecordingParserTest, EverySplitPointGivesTheSameErrorAndRowsBeforeIt) {
  constexpr std::string_view kBad = "time_ns,\"a\",b\n1,2,3\n2,\"x\"\"y\",4\n3,5,6\n";
  const Parsed whole = ParseWhole(kBad);
  EXPECT_EQ(whole.error, "t.csv:3:2: 'x\"y' is not a number");
  EXPECT_THAT(whole.time_ns, ElementsAre(1));
  for (size_t at = 0; at <= kBad.size(); ++at) {
    EXPECT_EQ(ParsePieces({kBad.substr(0, at), kBad.substr(at)}), whole) << "split at " << at;
  }
}

TEST(CsvRecordingParserTest, SemicolonFilesTakeADecimalPointToo) {
  // SKAB's layout: ';' and '.'; and a ';' file may mix both marks cell by cell.
  const Parsed p = ParseWhole("time_s;a;b\n0,5;0.054711;1,25\n1.5;-2;1e-3\n");
  ASSERT_EQ(p.error, "");
  EXPECT_THAT(p.time_ns, ElementsAre(kS / 2, 3 * kS / 2));
  EXPECT_EQ(p.column_bits[0], Bits({0.054711, -2.0}));
  EXPECT_EQ(p.column_bits[1], Bits({1.25, 1e-3}));
}

TEST(CsvRecordingParserTest, BothDecimalMarksInOneNumberAreRefused) {
  EXPECT_EQ(ParseWhole("time_ns;a\n0;1.234,5\n").error,
            "t.csv:2:2: '1.234,5' is not a number (the decimal mark is ',' or '.', not both: thousands separators "
            "are not read)");
  EXPECT_EQ(ParseWhole("time_ns;a\n0;1,234,5\n").error, "t.csv:2:2: '1,234,5' is not a number");
}

TEST(CsvRecordingParserTest, ACommaFileHasNoDecimalComma) {
  // In a ',' file a quoted "1,5" could be a thousands separator as well as a decimal comma.
  EXPECT_EQ(ParseWhole("time_ns,a\n0,\"1,5\"\n").error, "t.csv:2:2: '1,5' is not a number");
}

TEST(CsvRecordingParserTest, QuotedSeparatorsInCellsAndNames) {
  const Parsed p = ParseWhole("time_ns,\"flow, main\",\"a;b\"\n\" 5 \",\"1\",2\n");
  ASSERT_EQ(p.error, "t.csv:2:1: ' 5 ' is not an integer number of nanoseconds");  // blanks inside quotes stay
  const Parsed q = ParseWhole("time_ns,\"flow, main\",\"a;b\"\n5,\"1\",  \"2\"  \n");
  ASSERT_EQ(q.error, "");
  EXPECT_THAT(q.channel_names, ElementsAre("flow, main", "a;b"));
  EXPECT_THAT(q.time_ns, ElementsAre(5));
  EXPECT_EQ(q.column_bits[1], Bits({2.0}));
}

TEST(CsvRecordingParserTest, MisplacedQuotesAreErrorsOnTheirOwnLine) {
  // A stray quote inside an unquoted cell does not swallow the lines after it.
  EXPECT_EQ(ParseWhole("time_ns,a\n0,5\"3\n1,2\n").error,
            "t.csv:2:2: a '\"' inside an unquoted cell (quote the whole cell and double the quotes in it: "
            "\"a\"\"b\")");
  EXPECT_EQ(ParseWhole("time_ns,a\n0,\"5\"3\n").error, "t.csv:2:2: text after the closing quote of a quoted cell");
  EXPECT_EQ(ParseWhole("time_ns,a\n0,\"5\n1,2\n").error,
            "t.csv:2:2: a quoted cell is not closed (a '\"' is missing)");
}

TEST(CsvRecordingParserTest, OffsetsInEveryForm) {
  const Parsed p = ParseWhole(
      "datetime,a\n"
      "2024-03-09T14:03:00+02:00,1\n"
      "2024-03-09T12:03:01Z,2\n"
      "2024-03-09 13:03:02+0100,3\n"
      "2024-03-09 14:03:03+02,4\n"
      "2024-03-09T06:33:04.25-05:30,5\n");
  ASSERT_EQ(p.error, "");
  const int64_t t0 = (k20240309 + 12 * 3600 + 3 * 60) * kS;  // 12:03:00 UTC
  EXPECT_THAT(p.time_ns, ElementsAre(t0, t0 + kS, t0 + 2 * kS, t0 + 3 * kS, t0 + 4 * kS + kS / 4));
  EXPECT_THAT(p.warnings, IsEmpty());  // every time had an offset
}

TEST(CsvRecordingParserTest, BadOffsetsAreNotTimes) {
  for (const char* bad : {"2024-03-09T14:03:00+2", "2024-03-09T14:03:00+24:00", "2024-03-09T14:03:00+02:60",
                          "2024-03-09T14:03:00 +02:00", "2024-03-09T14:03:00Zulu"}) {
    EXPECT_EQ(ParseWhole(std::string("datetime,a\n") + bad + ",1\n").error,
              std::string("t.csv:2:1: '") + bad +
                  "' is not a date and time \"YYYY-MM-DD HH:MM:SS[.fraction][Z|+HH:MM]\"");
  }
}

TEST(CsvRecordingParserTest, NaiveTimesWithoutAZoneAreUtcWithOneWarning) {
  const Parsed p = ParseWhole("datetime;a\n2024-01-15 10:00:00;1\n2024-01-15 10:00:01;2\n");
  ASSERT_EQ(p.error, "");
  EXPECT_THAT(p.time_ns, ElementsAre((k20240115 + 10 * 3600) * kS, (k20240115 + 10 * 3600 + 1) * kS));
  EXPECT_THAT(p.warnings,
              ElementsAre("t.csv:2: times without a UTC offset are read as UTC; if they are local time, give their "
                          "zone (--timezone with an IANA name such as Europe/Paris) or write them with an offset "
                          "(\"+02:00\" or \"Z\")"));
}

TEST(CsvRecordingParserTest, NaiveTimesAreLocalTimeOfTheZoneInWinterAndSummer) {
  const Parsed p = ParseWhole("datetime,a\n2024-01-15 10:00:00,1\n2024-07-15 10:00:00,2\n2024-07-15 10:00:00Z,3\n",
                              Zone("Europe/Paris"));
  ASSERT_EQ(p.error, "");
  // CET is UTC+1, CEST UTC+2; an explicit offset wins over the zone.
  EXPECT_THAT(p.time_ns, ElementsAre((k20240115 + 9 * 3600) * kS, (k20240715 + 8 * 3600) * kS,
                                     (k20240715 + 10 * 3600) * kS));
  EXPECT_THAT(p.warnings, IsEmpty());
}

TEST(CsvRecordingParserTest, ATimeTheClocksSkippedIsAnError) {
  // 2024-03-31: Paris goes from 02:00 CET straight to 03:00 CEST.
  EXPECT_EQ(ParseWhole("datetime,a\n2024-03-31 02:30:00,1\n", Zone("Europe/Paris")).error,
            "t.csv:2:1: '2024-03-31 02:30:00' does not exist in Europe/Paris: the clocks moved forward over it");
}

TEST(CsvRecordingParserTest, TheRepeatedHourReadsInOrder) {
  // 2024-10-27: Paris goes from 03:00 CEST back to 02:00 CET, so 02:00-02:59 happens twice.
  const Parsed p = ParseWhole(
      "datetime,a\n2024-10-27 02:00:00,1\n2024-10-27 02:30:00,2\n2024-10-27 02:00:00,3\n"
      "2024-10-27 02:30:00,4\n2024-10-27 03:00:00,5\n",
      Zone("Europe/Paris"));
  ASSERT_EQ(p.error, "");
  const int64_t midnight = k20241027 * kS;  // 02:00 CEST is 00:00 UTC
  EXPECT_THAT(p.time_ns, ElementsAre(midnight, midnight + 1800 * kS, midnight + 3600 * kS, midnight + 5400 * kS,
                                     midnight + 7200 * kS));
}

TEST(CsvRecordingParserTest, AnUnknownZoneIsRefusedAtCreate) {
  absl::StatusOr<CsvRecordingParser> parser = CsvRecordingParser::Create("t.csv", Zone("Europe/Pariss"));
  ASSERT_FALSE(parser.ok());
  EXPECT_EQ(parser.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(parser.status().message(),
            "unknown time zone 'Europe/Pariss': give an IANA name such as Europe/Paris or UTC (from "
            "/usr/share/zoneinfo, Debian's tzdata)");
}

TEST(CsvRecordingParserTest, HeaderOnlyIsNoSamples) {
  EXPECT_EQ(ParseWhole("time_ns,a,b\r\n\r\n").error,
            "t.csv: no samples: the recording has a header (line 1) but no data line");
  EXPECT_EQ(ParseWhole("").error, "t.csv:1:1: empty file: expected a header line");
  EXPECT_EQ(ParseWhole("\xEF\xBB").error, "t.csv:1:1: first column must be time_ns, time_s or datetime, got '\\xEF\\xBB'");
}

TEST(CsvRecordingParserTest, ErrorsQuoteABoundedPrefixOfAHugeCell) {
  const std::string huge(500'000, '7');  // under max_line_bytes (1 MiB)
  const Parsed p = ParseWhole("time_ns,a\n0,1\n1," + huge + "x\n");
  EXPECT_EQ(p.error, "t.csv:3:2: '" + std::string(40, '7') + "... (500001 bytes)' is not a number");
  EXPECT_THAT(p.time_ns, ElementsAre(0));  // the rows before the bad line are kept
}

TEST(CsvRecordingParserTest, ANulByteDoesNotCutTheMessageBeforeItsReason) {
  const Parsed p = ParseWhole(std::string("time_ns,a\n0,1\0002\n", 16));
  EXPECT_EQ(p.error, "t.csv:2:2: '1\\x002' is not a number");
  EXPECT_EQ(p.error.find('\0'), std::string::npos);
}

TEST(CsvRecordingParserTest, BadTimesAndRaggedLinesNameLineAndField) {
  EXPECT_EQ(ParseWhole("time_ns,a\n5,1\n3,1\n").error,
            "t.csv:3:1: time '3' (3 ns) is not after the previous sample's (5 ns, line 2)");
  EXPECT_EQ(ParseWhole("time_ns,a,b\n0,1\n").error, "t.csv:2:3: expected 3 fields as in the header, got 2");
  EXPECT_EQ(ParseWhole("time_s;a\n1,5,5;1\n").error, "t.csv:2:1: '1,5,5' is not a number of seconds");
  EXPECT_EQ(ParseWhole("a,time_ns\n").error, "t.csv:1:1: first column must be time_ns, time_s or datetime, got 'a'");
  EXPECT_EQ(ParseWhole("time_ns,\"a\",a\n").error, "t.csv:1:3: duplicate column name 'a' (also column 2)");
}

TEST(CsvRecordingParserTest, ALineLongerThanTheLimitStopsTheParserWithoutBufferingIt) {
  RecordingOptions options;
  options.max_line_bytes = 16;
  absl::StatusOr<CsvRecordingParser> parser = CsvRecordingParser::Create("t.csv", options);
  ASSERT_TRUE(parser.ok());
  ASSERT_TRUE(parser->Feed("time_ns,a\n0,12345678901234\r\n1,").ok());  // 16 bytes and a CR: fits
  const std::string no_newline(1000, '9');
  const absl::Status status = parser->Feed(no_newline);
  EXPECT_EQ(status.message(),
            "t.csv:3:1: line is longer than the limit of 16 bytes (not a text recording? or a quoted cell whose "
            "closing '\"' is missing)");
  EXPECT_EQ(parser->Feed("\n2,3\n").message(), status.message());  // done: the same error again
  EXPECT_EQ(parser->Finish().message(), status.message());
  EXPECT_EQ(parser->pending_rows(), 1);
  // Whole or in pieces, the same error.
  EXPECT_EQ(ParseWhole("time_ns,a\n0,1\n1," + no_newline + "\n", options).error, status.message());
}

TEST(CsvRecordingParserTest, TakeRowsWithALimitKeepsTheRestInOrder) {
  absl::StatusOr<CsvRecordingParser> parser = CsvRecordingParser::Create("t.csv");
  ASSERT_TRUE(parser.ok());
  EXPECT_FALSE(parser->header_read());
  ASSERT_TRUE(parser->Feed("time_ns,a,b\n1,10,100\n2,20,200\n3,30,3").ok());
  EXPECT_TRUE(parser->header_read());
  EXPECT_EQ(parser->time_column(), "time_ns");
  EXPECT_EQ(parser->pending_rows(), 2);  // the last line has no line ending yet
  EXPECT_EQ(parser->last_row_line(), 3);
  SampleBlock block;
  EXPECT_EQ(parser->TakeRows(&block, 1), 1);
  EXPECT_THAT(block.time_ns, ElementsAre(1));
  EXPECT_THAT(block.columns[1], ElementsAre(100));
  ASSERT_TRUE(parser->Finish().ok());
  EXPECT_EQ(parser->pending_rows(), 2);
  EXPECT_EQ(parser->TakeRows(&block, 5), 2);
  EXPECT_THAT(block.time_ns, ElementsAre(2, 3));
  EXPECT_THAT(block.columns[0], ElementsAre(20, 30));
  EXPECT_THAT(block.columns[1], ElementsAre(200, 3));
  EXPECT_EQ(parser->rows_parsed(), 3);
  EXPECT_EQ(parser->Feed("4,4,4\n").code(), absl::StatusCode::kFailedPrecondition);
}

TEST(QuoteForErrorTest, KeepsPrintableAsciiEscapesTheRestAndCutsLongValues) {
  EXPECT_EQ(QuoteForError("p_in 1.5"), "p_in 1.5");
  EXPECT_EQ(QuoteForError(std::string_view("a\0b\\\n\xC3\xA9", 7)), "a\\x00b\\\\\\x0A\\xC3\\xA9");
  EXPECT_EQ(QuoteForError("abcdef", 3), "abc... (6 bytes)");
  EXPECT_EQ(QuoteForError("abc", 3), "abc");
  EXPECT_EQ(QuoteForError(""), "");
}

}  // namespace
}  // namespace hotfire::formats
