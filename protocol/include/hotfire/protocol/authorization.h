// Authorization metadata: every call carries `authorization: Bearer <token>`, the token a
// tenants file names by its SHA-256 (hotfire::auth::HashToken, docs/tenants.md). The client
// writes the value with BearerAuthorization; hotfired reads the token back with BearerToken.
//
// Plain functions on values; thread-safe.
#ifndef HOTFIRE_PROTOCOL_AUTHORIZATION_H_
#define HOTFIRE_PROTOCOL_AUTHORIZATION_H_

#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace hotfire::protocol {

inline constexpr char kAuthorizationMetadata[] = "authorization";

// "Bearer <token>", the value a client sends.
std::string BearerAuthorization(std::string_view token);

// Extracts the token from an `authorization` metadata value: "Bearer <token>" (scheme
// case-insensitive, exactly one space, a token of visible ASCII). UNAUTHENTICATED naming what is
// wrong otherwise ("authorization: ..."). The result is a view into `authorization`.
absl::StatusOr<std::string_view> BearerToken(std::string_view authorization);

}  // namespace hotfire::protocol

#endif  // HOTFIRE_PROTOCOL_AUTHORIZATION_H_
