#include "hotfire/detector_output.h"

namespace hotfire {

std::string_view DetectorStateName(DetectorState state) {
  switch (state) {
    case DetectorState::kWarmingUp: return "warming_up";
    case DetectorState::kCalibrating: return "calibrating";
    case DetectorState::kMonitoring: return "monitoring";
    case DetectorState::kDisarmed: return "disarmed";
    case DetectorState::kInputInvalid: return "input_invalid";
  }
  return "unknown";
}

std::string_view InputFaultName(InputFault fault) {
  switch (fault) {
    case InputFault::kNone: return "none";
    case InputFault::kNotFinite: return "not_finite";
    case InputFault::kNegativePressureDrop: return "negative_pressure_drop";
    case InputFault::kNonPositiveFlow: return "non_positive_flow";
    case InputFault::kTimeNotIncreasing: return "time_not_increasing";
  }
  return "unknown";
}

}  // namespace hotfire
