// The JSON the page receives: a session (list rows and the watch's header) and each
// WatchResponse of hotfired's WatchSession as one SSE event. Times of samples are seconds
// relative to the run's T0 (RunRecord.t0_ns), so the page never handles 64-bit nanoseconds
// (JavaScript numbers hold 53 bits); wall-clock times are RFC 3339 UTC strings and, for T0,
// milliseconds since the Unix epoch (for "UTC on hover").
//
// Event types: "session", "outputs" (decimated envelopes), "changes" (exact flag and state
// changes), "alarm" (raised, cleared, acknowledged), "notice"; see docs/dashboard.md for the
// fields. Pure functions; thread-safe.
#ifndef HOTFIRE_DASHBOARD_WATCH_JSON_H_
#define HOTFIRE_DASHBOARD_WATCH_JSON_H_

#include <cstdint>
#include <string>

#include "hotfire/formats/json_writer.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::dashboard {

// State, kind and direction words: hotfire/client/state_names.h (the CLI's too).

// (t_ns - t0_ns) / 1e9, computed in integers first so that no precision is lost at epoch clocks.
double RelativeSeconds(int64_t t_ns, int64_t t0_ns);

// A session as the page shows it. `backend` is the index of the hotfired it came from (in
// --hotfired order). "archived" is Session.archived: hotfired answered from its run archive (the
// registry has forgotten the run; it can be read, not watched). With `details`: the channels,
// detectors (with threshold_factor, the CUSUM's λ; a redline's "limits": its channel, low and high
// in the channel's unit and, converted as the engine converts samples, in SI, null when not set)
// and sample rate too.
void WriteSessionJson(const v1::Session& session, int backend, bool details, formats::JsonWriter& json);

// The SSE event type of a watch message ("" for a message this dashboard does not know).
std::string WatchEventType(const v1::WatchResponse& response);
// The event's data; `t0_ns` is the watched session's T0.
std::string WatchResponseJson(const v1::WatchResponse& response, int backend, int64_t t0_ns);

}  // namespace hotfire::dashboard

#endif  // HOTFIRE_DASHBOARD_WATCH_JSON_H_
