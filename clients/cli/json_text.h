// Small pieces of JSON text for the commands' --format json output: a string quoted and escaped
// (RFC 8259), a number that round-trips (non-finite as null). Pure functions; thread-safe.
#ifndef HOTFIRE_CLIENTS_CLI_JSON_TEXT_H_
#define HOTFIRE_CLIENTS_CLI_JSON_TEXT_H_

#include <string>
#include <string_view>

namespace hotfire::cli {

// "a\"b" for a"b; control characters as \u00XX. Bytes >= 0x80 are copied (UTF-8 passes through).
std::string JsonString(std::string_view text);

// The shortest text that reads back as `value` (%.17g at most); "null" for nan and infinities.
std::string JsonNumber(double value);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_JSON_TEXT_H_
