// Legacy JSON keys: field names hotfire.v1 had before v1 was frozen, still accepted when a file
// written with them is read. The messages are read through protobuf's JSON mapping, which knows
// only the current names (and their lowerCamelCase json_name), so the old keys are renamed in the
// text before it is parsed:
//
//   Cusum.lambda        -> threshold_factor   (run configurations; `lambda` is a Python keyword)
//   RunRecord.operator  -> operator_name      (run records; `operator` is a C++ keyword)
//
// Only object keys are renamed (a string value "lambda" stays), wherever they appear: no other
// message of the same file has a field of the old name. Everything else, whitespace and line
// breaks included, is kept byte for byte, so a parse error's line numbers still hold. Text that
// is not JSON is passed through as far as it goes; the parser then reports it.
//
// Pure functions of their arguments: thread-safe.
#ifndef HOTFIRE_FORMATS_LEGACY_JSON_KEYS_H_
#define HOTFIRE_FORMATS_LEGACY_JSON_KEYS_H_

#include <span>
#include <string>
#include <string_view>

namespace hotfire::formats {

struct KeyRename {
  std::string_view old_key;
  std::string_view new_key;
};

// The renames for a hotfire.v1.RunConfig file, and for messages holding a RunRecord.
inline constexpr KeyRename kRunConfigLegacyKeys[] = {{"lambda", "threshold_factor"}};
inline constexpr KeyRename kRunRecordLegacyKeys[] = {{"operator", "operator_name"}};

// `json` with every object key equal to a rename's old_key replaced by its new_key. A key is
// compared as written between its quotes (an escaped spelling of an old key is not renamed).
std::string RenameLegacyJsonKeys(std::string_view json, std::span<const KeyRename> renames);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_LEGACY_JSON_KEYS_H_
