#include "hotfire/dashboard/json_writer.h"

#include <limits>

#include "gtest/gtest.h"

namespace hotfire::dashboard {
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

}  // namespace
}  // namespace hotfire::dashboard
