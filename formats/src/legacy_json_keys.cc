#include "hotfire/formats/legacy_json_keys.h"

namespace hotfire::formats {
namespace {

bool IsJsonSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

}  // namespace

std::string RenameLegacyJsonKeys(std::string_view json, std::span<const KeyRename> renames) {
  std::string out;
  out.reserve(json.size() + 16);
  size_t i = 0;
  while (i < json.size()) {
    if (json[i] != '"') {
      out.push_back(json[i++]);
      continue;
    }
    // A string: find its closing quote, skipping escaped characters.
    size_t end = i + 1;
    while (end < json.size() && json[end] != '"') end += json[end] == '\\' ? 2 : 1;
    if (end >= json.size()) {  // unterminated: leave the rest to the parser
      out.append(json.substr(i));
      break;
    }
    const std::string_view content = json.substr(i + 1, end - i - 1);
    size_t next = end + 1;
    while (next < json.size() && IsJsonSpace(json[next])) ++next;
    const bool is_key = next < json.size() && json[next] == ':';
    std::string_view replacement = content;
    if (is_key) {
      for (const KeyRename& rename : renames) {
        if (content == rename.old_key) replacement = rename.new_key;
      }
    }
    out.push_back('"');
    out.append(replacement);
    out.push_back('"');
    i = end + 1;
  }
  return out;
}

}  // namespace hotfire::formats
