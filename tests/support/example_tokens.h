// The example tenants' tokens (deploy/tenants.example.tokens.txt: "tenant role token" per line),
// for the tests that start a real hotfired with deploy/tenants.example.json.
#ifndef HOTFIRE_TESTS_SUPPORT_EXAMPLE_TOKENS_H_
#define HOTFIRE_TESTS_SUPPORT_EXAMPLE_TOKENS_H_

#include <sstream>
#include <string>

#include "support/command_result.h"

namespace hotfire::testing {

// The token of `tenant`'s `role` ("writer", "operator", "viewer"); "" if the file has none.
inline std::string ExampleToken(const std::string& tenant, const std::string& role) {
  std::istringstream lines(ReadFile(std::string(HOTFIRE_SOURCE_DIR) + "/deploy/tenants.example.tokens.txt"));
  std::string t, r, token;
  while (lines >> t >> r >> token) {
    if (t == tenant && r == role) return token;
  }
  return "";
}

}  // namespace hotfire::testing

#endif  // HOTFIRE_TESTS_SUPPORT_EXAMPLE_TOKENS_H_
