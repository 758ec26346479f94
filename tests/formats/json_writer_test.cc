#include "hotfire/formats/json_writer.h"

#include <cstdlib>
#include <limits>
#include <string>

#include "gtest/gtest.h"

namespace hotfire::formats {
namespace {

TEST(JsonWriterTest, WritesNestedContainersWithCommas) {
  JsonWriter json;
  json.BeginObject().Key("a").Int(-3).Key("b").BeginArray().Uint(1).Bool(true).Null().EndArray();
  json.Key("c").BeginObject().EndObject().Key("d").String("x").EndObject();
  EXPECT_EQ(json.str(), R"({"a":-3,"b":[1,true,null],"c":{},"d":"x"})");
}

TEST(JsonWriterTest, NonFiniteNumbersBecomeNull) {
  JsonWriter json;
  json.BeginArray()
      .Double(std::numeric_limits<double>::quiet_NaN())
      .Double(std::numeric_limits<double>::infinity())
      .Double(-std::numeric_limits<double>::infinity())
      .Double(1.5)
      .Double(0.1, 3)
      .Double(6.46e6)
      .EndArray();
  EXPECT_EQ(json.str(), "[null,null,null,1.5,0.1,6460000]");
}

TEST(JsonWriterTest, EscapesQuotesControlsAndAngleBrackets) {
  EXPECT_EQ(JsonQuote("a\"b\\c\n\t\x01</script>"), R"("a\"b\\c\n\t\u0001\u003c/script>")");
}

TEST(JsonWriterTest, KeepsValidUtf8AndReplacesInvalidBytes) {
  EXPECT_EQ(JsonQuote("\xce\x94p"), "\"\xce\x94p\"");               // "Δp"
  EXPECT_EQ(JsonQuote("a\xff" "b"), "\"a\\ufffdb\"");               // a stray byte
  EXPECT_EQ(JsonQuote("\xc0\xaf"), "\"\\ufffd\\ufffd\"");           // overlong '/'
  EXPECT_EQ(JsonQuote("\xed\xa0\x80"), "\"\\ufffd\\ufffd\\ufffd\"");  // a UTF-16 surrogate
  EXPECT_EQ(JsonQuote("\xe2\x82"), "\"\\ufffd\\ufffd\"");           // cut short
}

TEST(JsonNumberTest, ShortestTextThatReadsBackAndNullForWhatJsonCannotWrite) {
  EXPECT_EQ(JsonNumber(0.1), "0.1");
  EXPECT_EQ(JsonNumber(-2.5), "-2.5");
  EXPECT_EQ(JsonNumber(1e-300), "1e-300");
  EXPECT_EQ(JsonNumber(-0.0), "-0");
  EXPECT_EQ(JsonNumber(1.0 / 3.0), "0.3333333333333333");  // 16 digits: 15 do not read back
  EXPECT_NE(std::strtod("0.333333333333333", nullptr), 1.0 / 3.0);
  EXPECT_EQ(JsonNumber(std::numeric_limits<double>::quiet_NaN()), "null");
  EXPECT_EQ(JsonNumber(std::numeric_limits<double>::infinity()), "null");
  EXPECT_EQ(JsonNumber(-std::numeric_limits<double>::infinity()), "null");
}

}  // namespace
}  // namespace hotfire::formats
