// JsonWriter: builds one compact JSON text (RFC 8259) by appending values in order; the
// dashboard's messages to the browser and the `hotfire` commands' --format json documents are
// made with it (JsonQuote and JsonNumber for text assembled by hand). Non-finite numbers become null (JSON has
// no NaN; the page draws null as a gap). Strings are escaped, with invalid UTF-8 bytes replaced
// by U+FFFD so the browser's JSON.parse never fails on a name from a bench.
//
// Not thread-safe; a value type. Misuse (a value where a key is due) is the caller's bug: the
// writer does not check nesting.
#ifndef HOTFIRE_FORMATS_JSON_WRITER_H_
#define HOTFIRE_FORMATS_JSON_WRITER_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace hotfire::formats {

// `text` as a JSON string literal, quotes included.
std::string JsonQuote(std::string_view text);

// `value` as a JSON number in shortest round-trip form (formats/csv_text.h's, so a value reads
// back bit for bit, "-0" included); "null" for NaN and infinities, which JSON cannot write.
std::string JsonNumber(double value);

class JsonWriter {
 public:
  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  JsonWriter& Key(std::string_view key);
  JsonWriter& String(std::string_view value);
  JsonWriter& Int(int64_t value);
  JsonWriter& Uint(uint64_t value);
  // %.*g with `digits` significant digits; NaN and infinities: null.
  JsonWriter& Double(double value, int digits = 9);
  JsonWriter& Bool(bool value);
  JsonWriter& Null();
  // An already encoded JSON value (from another writer), inserted as it is.
  JsonWriter& Raw(std::string_view json);

  const std::string& str() const { return out_; }

 private:
  void Separate();
  std::string out_;
  std::vector<bool> first_;  // per open container: no element written yet
  bool after_key_ = false;
};

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_JSON_WRITER_H_
