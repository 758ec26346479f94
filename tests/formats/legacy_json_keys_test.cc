#include "hotfire/formats/legacy_json_keys.h"

#include <string>

#include <gtest/gtest.h>

namespace hotfire::formats {
namespace {

TEST(LegacyJsonKeysTest, RenamesOnlyObjectKeysAndKeepsEveryOtherByte) {
  // Keys renamed wherever they are (nested, spaces or a line break before the colon); values,
  // array elements and keys that merely contain the old name are kept.
  const std::string given =
      "{\"cusum\": {\"lambda\" :\n 7, \"note\": \"lambda\"}, \"list\": [\"lambda\", 1],\n"
      " \"lambda_x\": 1, \"x_lambda\": \"lambda:\", \"lambda\"\t: {\"lambda\": 2}}";
  const std::string want =
      "{\"cusum\": {\"threshold_factor\" :\n 7, \"note\": \"lambda\"}, \"list\": [\"lambda\", 1],\n"
      " \"lambda_x\": 1, \"x_lambda\": \"lambda:\", \"threshold_factor\"\t: {\"threshold_factor\": 2}}";
  EXPECT_EQ(RenameLegacyJsonKeys(given, kRunConfigLegacyKeys), want);
}

TEST(LegacyJsonKeysTest, EscapedQuotesDoNotEndAString) {
  // The value holds an escaped quote followed by what looks like a key: it is one string.
  const std::string given = R"({"description": "say \"lambda\": here", "lambda": 3})";
  EXPECT_EQ(RenameLegacyJsonKeys(given, kRunConfigLegacyKeys),
            R"({"description": "say \"lambda\": here", "threshold_factor": 3})");
  // A backslash at the end of a value does not swallow the closing quote.
  EXPECT_EQ(RenameLegacyJsonKeys(R"({"a": "x\\", "lambda": 1})", kRunConfigLegacyKeys),
            R"({"a": "x\\", "threshold_factor": 1})");
}

TEST(LegacyJsonKeysTest, EachListRenamesItsOwnKeysOnly) {
  const std::string given = R"({"operator": "m.curie", "lambda": 2})";
  EXPECT_EQ(RenameLegacyJsonKeys(given, kRunRecordLegacyKeys), R"({"operator_name": "m.curie", "lambda": 2})");
  EXPECT_EQ(RenameLegacyJsonKeys(given, kRunConfigLegacyKeys), R"({"operator": "m.curie", "threshold_factor": 2})");
}

TEST(LegacyJsonKeysTest, TextThatIsNotJsonPassesThrough) {
  for (const std::string& text : {std::string(""), std::string("{\"lambda"), std::string("not json \"lambda\""),
                                 std::string("\"lambda\":")}) {
    const std::string out = RenameLegacyJsonKeys(text, kRunRecordLegacyKeys);
    EXPECT_EQ(out, text);
  }
  // An unterminated string after a key is kept as it is.
  EXPECT_EQ(RenameLegacyJsonKeys("{\"lambda\": \"abc", kRunConfigLegacyKeys), "{\"threshold_factor\": \"abc");
}

}  // namespace
}  // namespace hotfire::formats
