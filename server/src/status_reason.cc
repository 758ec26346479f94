#include "hotfire/server/status_reason.h"

#include "absl/strings/cord.h"
#include "absl/strings/string_view.h"

namespace hotfire::server {

absl::Status WithReason(absl::Status status, std::string_view reason) {
  if (status.ok()) return status;
  status.SetPayload(kReasonPayloadUrl, absl::Cord(absl::string_view(reason.data(), reason.size())));
  return status;
}

std::string StatusReason(const absl::Status& status) {
  const auto payload = status.GetPayload(kReasonPayloadUrl);
  if (!payload.has_value()) return {};
  return std::string(*payload);
}

absl::Status SessionLostError(std::string_view message) {
  return WithReason(absl::AbortedError(absl::string_view(message.data(), message.size())), kSessionLost);
}

bool IsSessionLost(const absl::Status& status) {
  return status.code() == absl::StatusCode::kAborted && StatusReason(status) == kSessionLost;
}

}  // namespace hotfire::server
