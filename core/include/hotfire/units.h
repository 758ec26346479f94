// Units of measured channels and their conversion to SI.
//
// Every channel declares its unit; the engine converts each sample to SI once, on input, so all
// detector arithmetic is in Pa, kg/s (or m^3/s), K. A gauge pressure additionally gets the run's
// ambient pressure added, so that P1 - P2 is right when one sensor is gauge and the other absolute.
// Accepted units (case-sensitive, as written in the table of docs/configuration.md):
//   pressure      Pa, kPa, bar, MPa, psi
//   mass flow     kg/s, g/s
//   volume flow   m3/s, l/min      (Eq. (5) holds for a volume flow too; c then has other units)
//   temperature   K, degC
//   other         1, g, A, V, and "" (no conversion)
// Thread-safe: pure functions and immutable values.
#ifndef HOTFIRE_UNITS_H_
#define HOTFIRE_UNITS_H_

#include <string_view>

#include "absl/status/statusor.h"

namespace hotfire {

enum class Quantity { kPressure, kMassFlow, kVolumeFlow, kTemperature, kOther };

// si = value * scale + offset.
struct UnitConversion {
  Quantity quantity = Quantity::kOther;
  double scale = 1.0;
  double offset = 0.0;

  double ToSi(double value) const { return value * scale + offset; }
  double FromSi(double si) const { return (si - offset) / scale; }
};

// InvalidArgumentError "unknown unit 'xyz' (accepted: Pa, kPa, ...)" for anything else.
absl::StatusOr<UnitConversion> ParseUnit(std::string_view unit);

std::string_view QuantityName(Quantity quantity);  // "pressure", "mass flow", ...

}  // namespace hotfire

#endif  // HOTFIRE_UNITS_H_
