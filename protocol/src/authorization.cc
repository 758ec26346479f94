#include "hotfire/protocol/authorization.h"

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace hotfire::protocol {

std::string BearerAuthorization(std::string_view token) {
  return absl::StrCat("Bearer ", absl::string_view(token.data(), token.size()));
}

absl::StatusOr<std::string_view> BearerToken(std::string_view authorization) {
  constexpr absl::string_view kScheme = "bearer";
  if (authorization.empty()) return absl::UnauthenticatedError("authorization: missing");
  const size_t space = authorization.find(' ');
  const std::string_view scheme = authorization.substr(0, space);
  if (!absl::EqualsIgnoreCase(absl::string_view(scheme.data(), scheme.size()), kScheme)) {
    return absl::UnauthenticatedError("authorization: expected the scheme \"Bearer <token>\"");
  }
  if (space == std::string_view::npos || space + 1 == authorization.size()) {
    return absl::UnauthenticatedError("authorization: no token after \"Bearer\"");
  }
  const std::string_view token = authorization.substr(space + 1);
  // RFC 6750's b64token has no spaces. Two spaces or a trailing one is refused, not trimmed: a
  // token is compared byte for byte, and a client that pads it has a bug worth seeing.
  for (const char c : token) {
    if (c <= 0x20 || c >= 0x7f) {
      return absl::UnauthenticatedError(
          "authorization: the token must follow \"Bearer\" after exactly one space and hold only "
          "visible ASCII characters");
    }
  }
  return token;
}

}  // namespace hotfire::protocol
