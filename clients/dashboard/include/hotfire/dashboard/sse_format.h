// The Server-Sent Events wire format (HTML Living Standard, "Server-sent events"): an event as
// `id:`, `event:` and `data:` lines ended by a blank line, and the Last-Event-ID a reconnecting
// browser sends back. Pure functions; thread-safe.
#ifndef HOTFIRE_DASHBOARD_SSE_FORMAT_H_
#define HOTFIRE_DASHBOARD_SSE_FORMAT_H_

#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "hotfire/dashboard/event_buffer.h"

namespace hotfire::dashboard {

// `id: N\nevent: TYPE\ndata: ...\n\n`; data with line breaks becomes several `data:` lines (the
// browser joins them with "\n"), so no payload can end an event early. CR and LF in the type
// are dropped for the same reason.
std::string FormatSseEvent(const SseEvent& event);

// A comment line (`: text`), ignored by browsers: keeps a quiet connection open through proxies.
std::string FormatSseComment(std::string_view text);

// The id after which a stream resumes: empty means 0 (from the start); otherwise decimal digits
// only, at most 20 of them, fitting uint64. Anything else: INVALID_ARGUMENT naming the value.
absl::StatusOr<uint64_t> ParseLastEventId(std::string_view value);

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_SSE_FORMAT_H_
