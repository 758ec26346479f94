// libFuzzer target for the tenants file loader (server/tenants.h): server::ParseTenantsJson on
// any bytes, then TenantRegistry::LoadFromProto of what it accepts, as hotfired does at start and
// on SIGHUP.
//
// The oracle, besides what the sanitizers catch:
//   - errors are INVALID_ARGUMENT; a file that parses loads, with one entry per tenant;
//   - every resolved quota is positive and at most the server's cap (ResolveQuotas caps, never
//     raises), and a quota the file leaves unset is the server's default;
//   - the file written back as JSON (protobuf's mapping) parses again to the same message.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "fuzz_require.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/message_differencer.h"
#include "hotfire/server/tenants.h"

namespace {

using hotfire::server::QuotaDefaults;
using hotfire::server::Quotas;

constexpr char kTarget[] = "tenants_fuzzer";

void Require(bool condition, const char* what, std::string_view detail = {}) {
  hotfire::fuzz::Require(condition, kTarget, what, detail);
}

template <typename T>
void RequireResolved(bool set, T file_value, T resolved, T cap, const char* what) {
  Require(resolved > 0 && resolved <= cap, what);
  Require(resolved == (set ? (file_value < cap ? file_value : cap) : cap), what);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view json(reinterpret_cast<const char*>(data), size);
  const absl::StatusOr<hotfire::v1::TenantsFile> file = hotfire::server::ParseTenantsJson(json);
  if (!file.ok()) {
    Require(file.status().code() == absl::StatusCode::kInvalidArgument, "an error that is not INVALID_ARGUMENT",
            file.status().ToString());
    return 0;
  }
  const QuotaDefaults caps;
  hotfire::server::TenantRegistry registry(caps);
  const absl::Status loaded = registry.LoadFromProto(*file);
  Require(loaded.ok(), "a file that parsed does not load", loaded.ToString());
  Require(registry.tenant_count() == file->tenants_size(), "tenant_count is not the file's tenants");
  for (const hotfire::v1::Tenant& tenant : file->tenants()) {
    const std::optional<Quotas> quotas = registry.TenantQuotas(tenant.name());
    Require(quotas.has_value(), "a tenant of the file without quotas");
    const hotfire::v1::TenantQuotas& set = tenant.quotas();
    RequireResolved(set.has_max_open_sessions(), set.max_open_sessions(), quotas->max_open_sessions,
                    caps.max_open_sessions, "max_open_sessions not the file's value capped");
    RequireResolved(set.has_max_samples_per_second(), set.max_samples_per_second(), quotas->max_samples_per_second,
                    caps.max_samples_per_second, "max_samples_per_second not the file's value capped");
    RequireResolved(set.has_burst_s(), set.burst_s(), quotas->burst_s, caps.burst_s,
                    "burst_s not the file's value capped");
    RequireResolved(set.has_max_detectors_per_session(), set.max_detectors_per_session(),
                    quotas->max_detectors_per_session, caps.max_detectors_per_session,
                    "max_detectors_per_session not the file's value capped");
  }

  std::string written;
  Require(google::protobuf::util::MessageToJsonString(*file, &written).ok(), "a loaded file does not print as JSON");
  const absl::StatusOr<hotfire::v1::TenantsFile> again = hotfire::server::ParseTenantsJson(written);
  Require(again.ok(), "a file that parsed does not parse once written back", again.status().ToString() + "\n" + written);
  Require(google::protobuf::util::MessageDifferencer::Equals(*again, *file), "a written-back file parses to another",
          written);
  return 0;
}
