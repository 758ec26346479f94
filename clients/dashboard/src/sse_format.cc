#include "hotfire/dashboard/sse_format.h"

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace hotfire::dashboard {

std::string FormatSseEvent(const SseEvent& event) {
  std::string type;
  for (char c : event.type) {
    if (c != '\r' && c != '\n') type.push_back(c);
  }
  std::string out = absl::StrCat("id: ", event.id, "\n");
  if (!type.empty()) absl::StrAppend(&out, "event: ", type, "\n");
  for (absl::string_view line : absl::StrSplit(absl::string_view(event.data.data(), event.data.size()),
                                               absl::ByAnyChar("\r\n"))) {
    absl::StrAppend(&out, "data: ", line, "\n");
  }
  out.push_back('\n');
  return out;
}

std::string FormatSseComment(std::string_view text) {
  std::string out = ": ";
  for (char c : text) {
    if (c != '\r' && c != '\n') out.push_back(c);
  }
  out += "\n\n";
  return out;
}

absl::StatusOr<uint64_t> ParseLastEventId(std::string_view value) {
  if (value.empty()) return uint64_t{0};
  const bool digits = value.size() <= 20 && value.find_first_not_of("0123456789") == std::string_view::npos;
  uint64_t id = 0;
  if (!digits || !absl::SimpleAtoi(absl::string_view(value.data(), value.size()), &id)) {
    return absl::InvalidArgumentError(
        absl::StrCat("Last-Event-ID: '", std::string(value.substr(0, 40)), "' is not an event id (decimal, fits 64 bits)"));
  }
  return id;
}

}  // namespace hotfire::dashboard
