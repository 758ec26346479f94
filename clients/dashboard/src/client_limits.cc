#include "hotfire/dashboard/client_limits.h"

#include <utility>

#include "absl/strings/str_cat.h"

namespace hotfire::dashboard {

absl::Status ClientLimits::Validate(const ClientLimitOptions& o) {
  if (o.max_connections_per_address < 1 || o.max_sse_per_address < 1 || o.max_sse < 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--max_connections_per_address (", o.max_connections_per_address, "), --max_sse_per_address (",
        o.max_sse_per_address, ") and --max_sse_clients (", o.max_sse, ") must each be at least 1"));
  }
  if (o.max_connections_per_address <= o.max_sse_per_address) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--max_connections_per_address (", o.max_connections_per_address, ") must be greater than --max_sse_per_address (",
        o.max_sse_per_address, "): an address holding all its live views must still be able to load the page"));
  }
  return absl::OkStatus();
}

ClientLimits::ClientLimits(ClientLimitOptions options) : options_(options) {}

void ClientLimits::EraseIfIdle(std::map<std::string, Held, std::less<>>::iterator it) {
  if (it->second.connections <= 0 && it->second.sse <= 0) held_.erase(it);
}

bool ClientLimits::AdmitConnection(std::string_view address) {
  absl::MutexLock lock(&mu_);
  auto it = held_.try_emplace(std::string(address)).first;
  if (it->second.connections >= options_.max_connections_per_address) {
    ++refusals_.connections;
    refusals_.last_address = std::string(address);
    return false;
  }
  ++it->second.connections;
  return true;
}

void ClientLimits::ReleaseConnection(std::string_view address) {
  absl::MutexLock lock(&mu_);
  auto it = held_.find(address);
  if (it == held_.end()) return;
  --it->second.connections;
  EraseIfIdle(it);
}

absl::Status ClientLimits::AcquireSse(std::string_view address) {
  absl::MutexLock lock(&mu_);
  auto it = held_.try_emplace(std::string(address)).first;
  if (it->second.sse >= options_.max_sse_per_address) {
    ++refusals_.sse;
    refusals_.last_address = std::string(address);
    EraseIfIdle(it);
    return absl::ResourceExhaustedError(absl::StrCat(
        "your address (", absl::string_view(address.data(), address.size()), ") already has ", options_.max_sse_per_address,
        " live views open (--max_sse_per_address); close a tab or window showing a run"));
  }
  if (sse_all_ >= options_.max_sse) {
    ++refusals_.sse;
    refusals_.last_address = std::string(address);
    EraseIfIdle(it);
    return absl::UnavailableError(absl::StrCat("the dashboard already serves ", options_.max_sse,
                                               " live views (--max_sse_clients); try again later"));
  }
  ++it->second.sse;
  ++sse_all_;
  return absl::OkStatus();
}

void ClientLimits::ReleaseSse(std::string_view address) {
  absl::MutexLock lock(&mu_);
  auto it = held_.find(address);
  if (it == held_.end()) return;
  --it->second.sse;
  --sse_all_;
  EraseIfIdle(it);
}

ClientUsage ClientLimits::Usage(std::string_view address) const {
  absl::MutexLock lock(&mu_);
  ClientUsage usage;
  usage.sse_all = sse_all_;
  if (auto it = held_.find(address); it != held_.end()) {
    usage.connections = it->second.connections;
    usage.sse = it->second.sse;
  }
  return usage;
}

ClientLimits::Refusals ClientLimits::TakeRefusals() {
  absl::MutexLock lock(&mu_);
  return std::exchange(refusals_, Refusals{});
}

}  // namespace hotfire::dashboard
