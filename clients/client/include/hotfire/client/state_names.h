// The words clients show for hotfire.v1's enums: a detector's state, a session's state, an alarm
// event's kind and direction. One place for them, so that the CLI's lines, the dashboard's JSON
// and people reading both see the same words. Each is the proto's value name without its prefix,
// in lower case ("warming_up", "open", "raised", "s1"); a value this build does not know (a newer
// server): "unknown". Plain functions; thread-safe.
#ifndef HOTFIRE_CLIENT_STATE_NAMES_H_
#define HOTFIRE_CLIENT_STATE_NAMES_H_

#include <string>

#include "hotfire/v1/session_service.pb.h"

namespace hotfire::client {

// DetectorStateProto: "warming_up", "calibrating", "monitoring", "disarmed", "input_invalid".
// Takes an int: outputs carry states as repeated int32.
std::string DetectorStateName(int state);
// SessionState: "open", "closed", "expired", "abandoned".
std::string SessionStateName(v1::SessionState state);
// AlarmEvent.Kind: "raised", "cleared", "acknowledged".
std::string EventKindName(v1::AlarmEvent::Kind kind);
// AlarmEvent.Direction: "s1" (residual above the model), "s2".
std::string DirectionName(v1::AlarmEvent::Direction direction);

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_STATE_NAMES_H_
