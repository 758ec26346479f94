#include "hotfire/auth/token_hash.h"

#include <openssl/evp.h>

#include "absl/strings/escaping.h"
#include "absl/strings/string_view.h"

namespace hotfire::auth {

std::string HashToken(std::string_view token) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int digest_length = 0;
  // One-shot digest. With SHA-256 from the default provider it fails only when memory runs out.
  if (EVP_Digest(token.data(), token.size(), digest, &digest_length, EVP_sha256(), nullptr) != 1 ||
      digest_length * 2 != kTokenHashLength) {
    return std::string();
  }
  return absl::BytesToHexString(
      absl::string_view(reinterpret_cast<const char*>(digest), digest_length));  // lowercase
}

}  // namespace hotfire::auth
