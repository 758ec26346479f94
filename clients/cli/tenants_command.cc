// hotfire tenants hash-token: prints the SHA-256 a tenants file stores for a token
// (docs/tenants.md). The token is read from standard input (one line; a trailing newline is not
// part of it) or from --token_file, never from the command line, where it would end up in the
// shell's history and in `ps`.
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client_flags.h"
#include "command_line.h"
#include "commands.h"
#include "hotfire/auth/token_hash.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::cli {
namespace {

int Fail(const std::string& message, int code) {
  std::fprintf(stderr, "hotfire tenants: %s\n", message.c_str());
  return code;
}

std::string StripLineEnd(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  return s;
}

}  // namespace

int TenantsCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp("hotfire tenants", "Helpers for hotfired's tenants file (docs/tenants.md).");
  std::string token_file;
  CLI::App* hash = AddVerb(*app, "hash-token",
                           "Prints the SHA-256 a tenants file stores for a token, read from stdin (one line) or "
                           "--token_file; never from the command line, where `ps` and the history would show it.");
  hash->add_option("--token_file", token_file, "file holding the token (a trailing newline is not part of it)");
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  std::string token;
  if (!token_file.empty()) {
    absl::StatusOr<std::string> text = formats::ReadTextFile(token_file);
    if (!text.ok()) return Fail(std::string(text.status().message()), kExitError);
    token = StripLineEnd(*text);
  } else {
    if (!std::getline(std::cin, token)) return Fail("no token on standard input", kExitUsage);
    token = StripLineEnd(token);
  }
  if (token.empty()) return Fail("the token is empty", kExitUsage);
  for (unsigned char c : token) {
    if (c < 0x21 || c > 0x7e) return Fail("a token is visible ASCII only (no spaces or control characters)", kExitUsage);
  }
  std::printf("%s\n", auth::HashToken(token).c_str());
  return kExitOk;
}

}  // namespace hotfire::cli
