#include "hotfire/formats/csv_text.h"

#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::formats {
namespace {

using ::testing::ElementsAre;

std::vector<std::pair<int64_t, std::string>> AllLines(std::string_view text) {
  CsvLineReader reader(text);
  std::vector<std::pair<int64_t, std::string>> lines;
  std::string_view line;
  int64_t number = 0;
  while (reader.Next(&line, &number)) lines.emplace_back(number, std::string(line));
  return lines;
}

TEST(CsvLineReaderTest, StripsCrlfAndLfAndSkipsEmptyLinesKeepingTheirNumbers) {
  using P = std::pair<int64_t, std::string>;
  EXPECT_THAT(AllLines("a\r\nb\n\r\n\nc"), ElementsAre(P{1, "a"}, P{2, "b"}, P{5, "c"}));
  EXPECT_THAT(AllLines("\xEF\xBB\xBFhead\n"), ElementsAre(P{1, "head"}));  // BOM skipped
  EXPECT_TRUE(AllLines("").empty());
}

TEST(SplitCsvFieldsTest, SplitsOnTheSeparatorAndTrimsBlanks) {
  std::vector<std::string_view> fields;
  SplitCsvFields(" a ;b\t;;", ';', &fields);
  EXPECT_THAT(fields, ElementsAre("a", "b", "", ""));
  SplitCsvFields("x;y", ',', &fields);
  EXPECT_THAT(fields, ElementsAre("x;y"));
}

TEST(CsvNumberTest, FormatsShortestRoundTrip) {
  EXPECT_EQ(FormatCsvDouble(0.1), "0.1");
  EXPECT_EQ(FormatCsvDouble(1e-300), "1e-300");
  EXPECT_EQ(FormatCsvDouble(-0.0), "-0");
  EXPECT_EQ(FormatCsvDouble(6000000.123456789), "6000000.123456789");
  EXPECT_EQ(FormatCsvDouble(-std::numeric_limits<double>::quiet_NaN()), "nan");
  EXPECT_EQ(FormatCsvDouble(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(FormatCsvDouble(100.0), "100");
}

TEST(CsvNumberTest, ParsesStrictly) {
  double v = 0;
  EXPECT_TRUE(ParseCsvDouble("nan", &v));
  EXPECT_TRUE(std::isnan(v));
  EXPECT_TRUE(ParseCsvDouble("-inf", &v));
  EXPECT_EQ(v, -std::numeric_limits<double>::infinity());
  EXPECT_TRUE(ParseCsvDouble("2.5e-3", &v));
  EXPECT_EQ(v, 0.0025);
  for (const char* bad : {"", "+1", "1 2", "1,5", "0x10", "e5", "1e999"}) {
    EXPECT_FALSE(ParseCsvDouble(bad, &v)) << bad;
  }
  int64_t i = 0;
  EXPECT_TRUE(ParseCsvInt64("-9223372036854775808", &i));
  EXPECT_EQ(i, std::numeric_limits<int64_t>::min());
  for (const char* bad : {"", "1.0", "9223372036854775808", "+3", "3x"}) {
    EXPECT_FALSE(ParseCsvInt64(bad, &i)) << bad;
  }
}

TEST(CsvErrorTest, NamesFileLineAndColumn) {
  const absl::Status status = CsvError("run.csv", 12, 3, "'x1' is not a number");
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(status.message()), "run.csv:12:3: 'x1' is not a number");
}

TEST(CsvCellTest, WritableCellsReadBackUnchanged) {
  EXPECT_TRUE(IsWritableCsvCell(""));
  EXPECT_TRUE(IsWritableCsvCell("Volume Flow RateRMS"));
  for (const char* bad : {"a,b", "a;b", "a\nb", "a\r", " a", "a\t"}) {
    EXPECT_FALSE(IsWritableCsvCell(bad)) << bad;
  }
}

}  // namespace
}  // namespace hotfire::formats
