#include "hotfire/client/state_names.h"

namespace hotfire::client {

std::string DetectorStateName(int state) {
  switch (state) {
    case v1::DETECTOR_STATE_WARMING_UP: return "warming_up";
    case v1::DETECTOR_STATE_CALIBRATING: return "calibrating";
    case v1::DETECTOR_STATE_MONITORING: return "monitoring";
    case v1::DETECTOR_STATE_DISARMED: return "disarmed";
    case v1::DETECTOR_STATE_INPUT_INVALID: return "input_invalid";
    default: return "unknown";
  }
}

std::string SessionStateName(v1::SessionState state) {
  switch (state) {
    case v1::SESSION_STATE_OPEN: return "open";
    case v1::SESSION_STATE_CLOSED: return "closed";
    case v1::SESSION_STATE_EXPIRED: return "expired";
    case v1::SESSION_STATE_ABANDONED: return "abandoned";
    default: return "unknown";
  }
}

std::string EventKindName(v1::AlarmEvent::Kind kind) {
  switch (kind) {
    case v1::AlarmEvent::KIND_RAISED: return "raised";
    case v1::AlarmEvent::KIND_CLEARED: return "cleared";
    case v1::AlarmEvent::KIND_ACKNOWLEDGED: return "acknowledged";
    default: return "unknown";
  }
}

std::string DirectionName(v1::AlarmEvent::Direction direction) {
  switch (direction) {
    case v1::AlarmEvent::DIRECTION_S1: return "s1";
    case v1::AlarmEvent::DIRECTION_S2: return "s2";
    default: return "unknown";
  }
}

}  // namespace hotfire::client
