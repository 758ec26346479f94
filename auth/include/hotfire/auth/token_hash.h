// HashToken: the form in which a tenants file holds a token (proto/hotfire/v1/tenants.proto,
// TokenEntry.sha256): the lowercase hex SHA-256 (FIPS 180-4) of the token's bytes, 64 characters.
// hotfired hashes each presented token and compares it with the file's (server/src/tenants.cc,
// in constant time); `hotfire tenants hash-token` prints it for an administrator to paste into
// the file (docs/tenants.md). Tokens themselves are never stored.
//
// A plain function (OpenSSL's one-shot EVP digest); thread-safe.
#ifndef HOTFIRE_AUTH_TOKEN_HASH_H_
#define HOTFIRE_AUTH_TOKEN_HASH_H_

#include <cstddef>
#include <string>
#include <string_view>

namespace hotfire::auth {

inline constexpr size_t kTokenHashLength = 64;  // hex digits of a SHA-256

// Lowercase hex SHA-256 of `token`'s bytes. Empty only when the digest cannot be computed
// (OpenSSL out of memory): a value no stored hash equals, never a fixed digest a file could hold.
std::string HashToken(std::string_view token);

}  // namespace hotfire::auth

#endif  // HOTFIRE_AUTH_TOKEN_HASH_H_
