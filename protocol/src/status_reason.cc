#include "hotfire/protocol/status_reason.h"

#include "absl/strings/cord.h"
#include "absl/strings/string_view.h"

namespace hotfire::protocol {
namespace {

// Where the reason lives inside an absl::Status: a payload, never itself on the wire.
constexpr char kReasonPayloadUrl[] = "type.hotfire.dev/hotfire.reason";

bool ReasonChar(char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-'; }

}  // namespace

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

std::string_view ParseReasonTrailer(std::string_view value) {
  if (value.empty() || value.size() > kMaxReasonLength) return {};
  for (const char c : value) {
    if (!ReasonChar(c)) return {};
  }
  return value;
}

}  // namespace hotfire::protocol
