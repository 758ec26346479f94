#include "hotfire/server/admission.h"

#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace hotfire::server {
namespace {

// "3 open", or "2 open and 1 being created" while reservations are held.
std::string OpenCount(int32_t open, int32_t reserved) {
  if (reserved == 0) return absl::StrCat(open, " open");
  return absl::StrCat(open, " open and ", reserved, " being created");
}

}  // namespace

Admission::Admission(int32_t max_sessions_total, int32_t max_watchers_total)
    : max_sessions_total_(max_sessions_total), max_watchers_total_(max_watchers_total) {}

void Admission::Reserved(const std::string& tenant, int32_t* count, double* samples_per_second) const {
  *count = 0;
  *samples_per_second = 0;
  for (const auto& [id, held] : reserved_) {
    if (held.tenant != tenant) continue;
    ++*count;
    *samples_per_second += held.samples_per_second;
  }
}

absl::StatusOr<Admission::Reservation> Admission::Reserve(const Demand& demand, const OpenLoad& open) {
  const double rate = demand.samples_per_second;
  if (!std::isfinite(rate) || rate <= 0) {
    return absl::InvalidArgumentError(absl::StrFormat("config.sample_rate_hz: must be finite and > 0, got %g", rate));
  }
  const TenantAllowance& allowance = demand.allowance;
  if (demand.detectors > allowance.max_detectors_per_session) {
    return absl::ResourceExhaustedError(absl::StrCat("detectors: ", demand.detectors, " exceeds the limit of ",
                                                     allowance.max_detectors_per_session,
                                                     " (max_detectors_per_session of tenant '", demand.tenant, "')"));
  }
  int32_t tenant_reserved = 0;
  double tenant_reserved_rate = 0;
  Reserved(demand.tenant, &tenant_reserved, &tenant_reserved_rate);
  if (open.tenant + tenant_reserved >= allowance.max_open_sessions) {
    return absl::ResourceExhaustedError(absl::StrCat("open sessions: tenant '", demand.tenant, "' has ",
                                                     OpenCount(open.tenant, tenant_reserved), ", the limit is ",
                                                     allowance.max_open_sessions, " (max_open_sessions)"));
  }
  const int32_t reserved = static_cast<int32_t>(reserved_.size());
  if (open.total + reserved >= max_sessions_total_) {
    return absl::ResourceExhaustedError(absl::StrCat("open sessions: the server has ", OpenCount(open.total, reserved),
                                                     ", the limit is ", max_sessions_total_, " (max_sessions_total)"));
  }
  const double held = open.tenant_samples_per_second + tenant_reserved_rate;
  if (held + rate > allowance.max_samples_per_second) {
    const std::string building =
        tenant_reserved == 0 ? "" : absl::StrFormat(" and %g by sessions being created", tenant_reserved_rate);
    return absl::ResourceExhaustedError(absl::StrFormat(
        "samples per second: tenant '%s' has %g declared by its open sessions%s, this run declares %g, the limit is "
        "%g (max_samples_per_second)",
        demand.tenant, open.tenant_samples_per_second, building, rate, allowance.max_samples_per_second));
  }
  const Reservation id = next_++;
  reserved_.emplace(id, Held{demand.tenant, rate});
  return id;
}

void Admission::Release(Reservation reservation) { reserved_.erase(reservation); }

absl::Status Admission::AdmitWatcher() {
  if (watchers_ >= max_watchers_total_) {
    return absl::ResourceExhaustedError(
        absl::StrCat("watchers: the server's limit of ", max_watchers_total_, " is reached (max_watchers_total)"));
  }
  ++watchers_;
  return absl::OkStatus();
}

void Admission::ReleaseWatcher() {
  if (watchers_ > 0) --watchers_;
}

}  // namespace hotfire::server
