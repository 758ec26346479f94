#include "hotfire/server/tenants.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <openssl/crypto.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "google/protobuf/util/json_util.h"
#include "hotfire/auth/token_hash.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::server {

namespace {

constexpr size_t kMaxTenantNameLength = 64;
constexpr size_t kMaxLabelLength = 128;  // labels are logged: short, one line
constexpr size_t kSha256HexLength = auth::kTokenHashLength;

// Debian's Abseil is built with its own absl::string_view, not std::string_view: convert.
absl::string_view Absl(std::string_view text) { return absl::string_view(text.data(), text.size()); }

// --- Validation of a TenantsFile -------------------------------------------------------------

bool IsTenantNameChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
}

absl::Status ValidateName(const std::string& name, const std::string& field) {
  if (name.empty()) return absl::InvalidArgumentError(absl::StrFormat("%s: required", field));
  if (name.size() > kMaxTenantNameLength) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: at most %d characters, got %d", field,
                                                      kMaxTenantNameLength, name.size()));
  }
  if (!std::all_of(name.begin(), name.end(), IsTenantNameChar)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: only [a-z0-9_-] allowed, got \"%s\"", field, absl::CHexEscape(name)));
  }
  return absl::OkStatus();
}

// The hash is not the token, but it is still not echoed: a length or a position is enough to fix
// a typo.
absl::Status ValidateSha256(const std::string& sha256, const std::string& field) {
  if (sha256.empty()) return absl::InvalidArgumentError(absl::StrFormat("%s: required", field));
  if (sha256.size() != kSha256HexLength) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: must be %d lowercase hex digits (SHA-256), got %d characters", field,
                        kSha256HexLength, sha256.size()));
  }
  for (size_t i = 0; i < sha256.size(); ++i) {
    const char c = sha256[i];
    if ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f')) continue;
    const char* what = (c >= 'A' && c <= 'F') ? "an uppercase hex digit" : "not a hex digit";
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: must be %d lowercase hex digits (SHA-256), character %d is %s", field,
        kSha256HexLength, i, what));
  }
  return absl::OkStatus();
}

absl::Status ValidateLabel(const std::string& label, const std::string& field) {
  if (label.size() > kMaxLabelLength) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: at most %d characters, got %d", field,
                                                      kMaxLabelLength, label.size()));
  }
  // Labels go into log lines: a newline or an escape sequence in one would forge or garble them.
  for (const char c : label) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte == 0x7f) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s: must not contain control characters", field));
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateRole(v1::Role role, const std::string& field) {
  if (role == v1::ROLE_UNSPECIFIED) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: required (ROLE_VIEWER, ROLE_OPERATOR or ROLE_WRITER)", field));
  }
  // proto3 enums are open: JSON may carry a number that names no role.
  if (role != v1::ROLE_VIEWER && role != v1::ROLE_OPERATOR && role != v1::ROLE_WRITER) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: must be ROLE_VIEWER, ROLE_OPERATOR or ROLE_WRITER, got %d", field, static_cast<int>(role)));
  }
  return absl::OkStatus();
}

absl::Status ValidatePositive(int32_t value, const std::string& field) {
  if (value <= 0) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: must be > 0, got %d", field, value));
  }
  return absl::OkStatus();
}

absl::Status ValidatePositive(double value, const std::string& field) {
  // JSON's "NaN" and "Infinity" parse into a double field; neither is a quota.
  if (!std::isfinite(value) || value <= 0) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: must be finite and > 0, got %g", field, value));
  }
  return absl::OkStatus();
}

absl::Status ValidateQuotas(const v1::TenantQuotas& quotas, const std::string& field) {
  if (quotas.has_max_open_sessions()) {
    if (absl::Status s = ValidatePositive(quotas.max_open_sessions(), field + ".max_open_sessions");
        !s.ok()) {
      return s;
    }
  }
  if (quotas.has_max_samples_per_second()) {
    if (absl::Status s =
            ValidatePositive(quotas.max_samples_per_second(), field + ".max_samples_per_second");
        !s.ok()) {
      return s;
    }
  }
  if (quotas.has_burst_s()) {
    if (absl::Status s = ValidatePositive(quotas.burst_s(), field + ".burst_s"); !s.ok()) return s;
  }
  if (quotas.has_max_detectors_per_session()) {
    if (absl::Status s = ValidatePositive(quotas.max_detectors_per_session(),
                                          field + ".max_detectors_per_session");
        !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

// The whole file, first error wins (fields in file order). Errors are INVALID_ARGUMENT naming
// the field by its proto name and indices, e.g. "tenants[1].tokens[0].sha256".
absl::Status ValidateTenantsFile(const v1::TenantsFile& file) {
  absl::flat_hash_map<std::string, std::string> name_seen;  // name -> field that first had it
  absl::flat_hash_map<std::string, std::string> hash_seen;  // sha256 -> field that first had it
  for (int t = 0; t < file.tenants_size(); ++t) {
    const v1::Tenant& tenant = file.tenants(t);
    const std::string tenant_field = absl::StrFormat("tenants[%d]", t);
    const std::string name_field = tenant_field + ".name";
    if (absl::Status s = ValidateName(tenant.name(), name_field); !s.ok()) return s;
    if (auto [it, inserted] = name_seen.try_emplace(tenant.name(), name_field); !inserted) {
      return absl::InvalidArgumentError(
          absl::StrFormat("%s: \"%s\" duplicates %s", name_field, tenant.name(), it->second));
    }
    for (int k = 0; k < tenant.tokens_size(); ++k) {
      const v1::TenantToken& token = tenant.tokens(k);
      const std::string token_field = absl::StrFormat("%s.tokens[%d]", tenant_field, k);
      const std::string sha_field = token_field + ".sha256";
      if (absl::Status s = ValidateSha256(token.sha256(), sha_field); !s.ok()) return s;
      // Within a tenant too: one token with two roles would make its role depend on file order.
      if (auto [it, inserted] = hash_seen.try_emplace(token.sha256(), sha_field); !inserted) {
        return absl::InvalidArgumentError(
            absl::StrFormat("%s: the same token hash as %s", sha_field, it->second));
      }
      if (absl::Status s = ValidateRole(token.role(), token_field + ".role"); !s.ok()) return s;
      if (absl::Status s = ValidateLabel(token.label(), token_field + ".label"); !s.ok()) return s;
    }
    if (absl::Status s = ValidateQuotas(tenant.quotas(), tenant_field + ".quotas"); !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

// A set quota is capped at the server's limit rather than refused: the tenants file is written
// for the service as a whole, and a server started with tighter flags (a smaller machine, a test)
// should still load it, giving every tenant at most what this server allows.
Quotas ResolveQuotas(const v1::TenantQuotas& set, const QuotaDefaults& caps) {
  Quotas q;
  q.max_open_sessions = set.has_max_open_sessions()
                            ? std::min(set.max_open_sessions(), caps.max_open_sessions)
                            : caps.max_open_sessions;
  q.max_samples_per_second = set.has_max_samples_per_second()
                                 ? std::min(set.max_samples_per_second(), caps.max_samples_per_second)
                                 : caps.max_samples_per_second;
  q.burst_s = set.has_burst_s() ? std::min(set.burst_s(), caps.burst_s) : caps.burst_s;
  q.max_detectors_per_session =
      set.has_max_detectors_per_session()
          ? std::min(set.max_detectors_per_session(), caps.max_detectors_per_session)
          : caps.max_detectors_per_session;
  return q;
}

// --- Peers -----------------------------------------------------------------------------------

// "%5B" -> '[' and the like; nullopt if a '%' is not followed by two hex digits.
std::optional<std::string> PercentDecode(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '%') {
      out.push_back(text[i]);
      continue;
    }
    if (i + 2 >= text.size()) return std::nullopt;
    if (!absl::ascii_isxdigit(text[i + 1]) || !absl::ascii_isxdigit(text[i + 2])) {
      return std::nullopt;
    }
    const std::string byte = absl::HexStringToBytes(Absl(text.substr(i + 1, 2)));
    out.push_back(byte[0]);
    i += 2;
  }
  return out;
}

bool IsPort(std::string_view port) {
  if (port.empty() || port.size() > 5) return false;
  if (!std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return false;
  }
  int value = 0;
  return absl::SimpleAtoi(Absl(port), &value) && value <= 65535;
}

// "127.0.0.1:5000"
bool IsLoopbackIpv4HostPort(std::string_view host_port) {
  const size_t colon = host_port.rfind(':');
  if (colon == std::string_view::npos || !IsPort(host_port.substr(colon + 1))) return false;
  const std::string host(host_port.substr(0, colon));
  in_addr address{};
  if (inet_pton(AF_INET, host.c_str(), &address) != 1) return false;
  return (ntohl(address.s_addr) >> 24) == 127;  // 127.0.0.0/8
}

// "[::1]:5000" (gRPC may percent-encode the brackets: "%5B::1%5D:5000").
bool IsLoopbackIpv6HostPort(std::string_view encoded) {
  const std::optional<std::string> decoded = PercentDecode(encoded);
  if (!decoded.has_value()) return false;
  const std::string_view host_port = *decoded;
  if (!absl::StartsWith(Absl(host_port), "[")) return false;
  const size_t close = host_port.find("]:");
  if (close == std::string_view::npos || !IsPort(host_port.substr(close + 2))) return false;
  // A zone ("fe80::1%eth0") is not parsed by inet_pton: such a peer is not loopback anyway.
  const std::string host(host_port.substr(1, close - 1));
  in6_addr address{};
  if (inet_pton(AF_INET6, host.c_str(), &address) != 1) return false;
  if (IN6_IS_ADDR_LOOPBACK(&address)) return true;
  return IN6_IS_ADDR_V4MAPPED(&address) && address.s6_addr[12] == 127;  // ::ffff:127.0.0.0/104
}

}  // namespace

std::string_view RoleName(Role role) {
  switch (role) {
    case Role::kViewer:
      return "viewer";
    case Role::kOperator:
      return "operator";
    case Role::kWriter:
      return "writer";
  }
  return "unknown";
}

absl::StatusOr<v1::TenantsFile> ParseTenantsJson(std::string_view json) {
  v1::TenantsFile file;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;  // a misspelt quota must not silently become unlimited
  const auto parsed = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(json.data(), json.size()), &file, options);
  if (!parsed.ok()) {
    const auto message = parsed.message();
    return absl::InvalidArgumentError(absl::StrFormat(
        "invalid JSON: %s", std::string_view(message.data(), message.size())));
  }
  if (absl::Status s = ValidateTenantsFile(file); !s.ok()) return s;
  return file;
}

// Immutable once built: readers hold a shared_ptr to it, Load swaps the pointer.
struct TenantRegistry::Table {
  struct Entry {
    std::string sha256;  // lowercase hex, as in the file
    Principal principal;
  };
  absl::flat_hash_map<std::string, Entry> by_hash;
  absl::flat_hash_map<std::string, Quotas> quotas_by_tenant;
};

TenantRegistry::TenantRegistry(QuotaDefaults defaults)
    : defaults_(defaults), table_(std::make_shared<const Table>()) {}

absl::Status TenantRegistry::Load(const std::string& path) {
  absl::StatusOr<std::string> text = formats::ReadTextFile(path);
  if (!text.ok()) return text.status();  // names the path already
  absl::StatusOr<v1::TenantsFile> file = ParseTenantsJson(*text);
  if (!file.ok()) {
    return absl::Status(file.status().code(),
                        absl::StrFormat("%s: %s", path, file.status().message()));
  }
  return LoadFromProto(*file);
}

absl::Status TenantRegistry::LoadFromProto(const v1::TenantsFile& file) {
  if (absl::Status s = ValidateTenantsFile(file); !s.ok()) return s;
  auto table = std::make_shared<Table>();
  for (const v1::Tenant& tenant : file.tenants()) {
    const Quotas quotas = ResolveQuotas(tenant.quotas(), defaults_);
    table->quotas_by_tenant.emplace(tenant.name(), quotas);
    for (const v1::TenantToken& token : tenant.tokens()) {
      Table::Entry entry;
      entry.sha256 = token.sha256();
      entry.principal.tenant = tenant.name();
      entry.principal.role = static_cast<Role>(token.role());  // same numbering, validated above
      entry.principal.label = token.label();
      entry.principal.quotas = quotas;
      table->by_hash.emplace(token.sha256(), std::move(entry));
    }
  }
  std::shared_ptr<const Table> old;
  {
    absl::MutexLock lock(&mu_);
    old = std::exchange(table_, std::move(table));
  }
  // `old` is freed here, outside the lock (or later, by the last reader still holding it).
  return absl::OkStatus();
}

absl::StatusOr<Principal> TenantRegistry::Authenticate(std::string_view token) const {
  if (token.empty()) return absl::UnauthenticatedError("empty token");
  // Hashing first: the lookup below then depends only on the digest, whose timing tells a caller
  // nothing about how close a guess came to a real token.
  const std::string hash = auth::HashToken(token);
  if (hash.size() != kSha256HexLength) return absl::InternalError("cannot hash the token");
  std::shared_ptr<const Table> table;
  {
    absl::MutexLock lock(&mu_);
    table = table_;
  }
  const auto it = table->by_hash.find(hash);
  if (it == table->by_hash.end() ||
      CRYPTO_memcmp(it->second.sha256.data(), hash.data(), kSha256HexLength) != 0) {
    return absl::UnauthenticatedError("unknown token");
  }
  return it->second.principal;
}

std::optional<Quotas> TenantRegistry::TenantQuotas(const std::string& tenant) const {
  std::shared_ptr<const Table> table;
  {
    absl::MutexLock lock(&mu_);
    table = table_;
  }
  const auto it = table->quotas_by_tenant.find(tenant);
  if (it == table->quotas_by_tenant.end()) return std::nullopt;
  return it->second;
}

int TenantRegistry::tenant_count() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(table_->quotas_by_tenant.size());
}

bool IsLoopbackPeer(std::string_view peer) {
  // Unix-domain sockets reach only this machine (the server side often sees an empty path).
  if (absl::StartsWith(Absl(peer), "unix:") || absl::StartsWith(Absl(peer), "unix-abstract:")) return true;
  if (absl::StartsWith(Absl(peer), "ipv4:")) return IsLoopbackIpv4HostPort(peer.substr(5));
  if (absl::StartsWith(Absl(peer), "ipv6:")) return IsLoopbackIpv6HostPort(peer.substr(5));
  return false;
}

}  // namespace hotfire::server
