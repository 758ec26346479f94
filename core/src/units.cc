#include "hotfire/units.h"

#include <array>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {
namespace {

struct UnitEntry {
  std::string_view name;
  UnitConversion conversion;
};

// Exact SI definitions: 1 bar = 1e5 Pa; 1 psi = 6894.757293168 Pa (NIST SP 811, B.8);
// 0 degC = 273.15 K; 1 l/min = 1e-3/60 m^3/s.
constexpr std::array<UnitEntry, 15> kUnits = {{
    {"Pa", {Quantity::kPressure, 1.0, 0.0}},
    {"kPa", {Quantity::kPressure, 1e3, 0.0}},
    {"bar", {Quantity::kPressure, 1e5, 0.0}},
    {"MPa", {Quantity::kPressure, 1e6, 0.0}},
    {"psi", {Quantity::kPressure, 6894.757293168, 0.0}},
    {"kg/s", {Quantity::kMassFlow, 1.0, 0.0}},
    {"g/s", {Quantity::kMassFlow, 1e-3, 0.0}},
    {"m3/s", {Quantity::kVolumeFlow, 1.0, 0.0}},
    {"l/min", {Quantity::kVolumeFlow, 1e-3 / 60.0, 0.0}},
    {"K", {Quantity::kTemperature, 1.0, 0.0}},
    {"degC", {Quantity::kTemperature, 1.0, 273.15}},
    {"1", {Quantity::kOther, 1.0, 0.0}},
    {"g", {Quantity::kOther, 1.0, 0.0}},
    {"A", {Quantity::kOther, 1.0, 0.0}},
    {"V", {Quantity::kOther, 1.0, 0.0}},
}};

}  // namespace

absl::StatusOr<UnitConversion> ParseUnit(std::string_view unit) {
  if (unit.empty()) return UnitConversion{};
  for (const UnitEntry& entry : kUnits) {
    if (entry.name == unit) return entry.conversion;
  }
  // Debian's Abseil is built with its own absl::string_view, not std::string_view: convert.
  std::string accepted;
  for (const UnitEntry& entry : kUnits) {
    absl::StrAppend(&accepted, accepted.empty() ? "" : ", ", absl::string_view(entry.name.data(), entry.name.size()));
  }
  return absl::InvalidArgumentError(absl::StrCat("unknown unit '", std::string(unit),
                                                 "' (accepted: ", accepted, ", or empty for none)"));
}

std::string_view QuantityName(Quantity quantity) {
  switch (quantity) {
    case Quantity::kPressure: return "pressure";
    case Quantity::kMassFlow: return "mass flow";
    case Quantity::kVolumeFlow: return "volume flow";
    case Quantity::kTemperature: return "temperature";
    case Quantity::kOther: return "other";
  }
  return "unknown";
}

}  // namespace hotfire
