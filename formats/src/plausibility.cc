#include "hotfire/formats/plausibility.h"

#include <algorithm>
#include <cmath>
#include <string_view>
#include <utility>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "hotfire/units.h"

namespace hotfire::formats {
namespace {

struct QuantityRange {
  double min_si;
  double max_si;
  double typical_si;                     // ranks alternative units: the nearest (in log) first
  double impossible_below_si;            // NaN: no physical bound checked
  std::string_view si_unit;
  std::vector<std::string_view> units;   // every unit of the quantity (units.h)
};

const QuantityRange* RangeOf(Quantity quantity) {
  static const QuantityRange kPressure{1e2, 1e8, 1e6, 0.0, "Pa", {"Pa", "kPa", "bar", "MPa", "psi"}};
  static const QuantityRange kMassFlow{-1.0, 5e3, 1.0, NAN, "kg/s", {"kg/s", "g/s"}};
  static const QuantityRange kVolumeFlow{-1e-3, 5.0, 1e-3, NAN, "m3/s", {"m3/s", "l/min"}};
  static const QuantityRange kTemperature{1.0, 4e3, 300.0, 0.0, "K", {"K", "degC"}};
  switch (quantity) {
    case Quantity::kPressure: return &kPressure;
    case Quantity::kMassFlow: return &kMassFlow;
    case Quantity::kVolumeFlow: return &kVolumeFlow;
    case Quantity::kTemperature: return &kTemperature;
    case Quantity::kOther: return nullptr;
  }
  return nullptr;
}

// The units other than `declared` under which `raw` (+ offset) lands within [min_si, max_si],
// nearest to the typical value first.
std::vector<std::string> LikelyUnits(const QuantityRange& range, std::string_view declared, double raw, double offset,
                                     double min_si, double max_si) {
  std::vector<std::pair<double, std::string>> scored;
  for (std::string_view unit : range.units) {
    if (unit == declared) continue;
    absl::StatusOr<UnitConversion> conversion = ParseUnit(unit);
    if (!conversion.ok()) continue;
    const double si = conversion->ToSi(raw) + offset;
    if (si < min_si || si > max_si) continue;
    const double score = si > 0 && range.typical_si > 0 ? std::abs(std::log(si / range.typical_si)) : 0.0;
    scored.emplace_back(score, std::string(unit));
  }
  std::stable_sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> units;
  for (auto& [score, unit] : scored) units.push_back(std::move(unit));
  return units;
}

std::string Question(const std::vector<std::string>& units) {
  if (units.empty()) return "check its unit and scaling";
  std::string list = units.front();
  for (size_t i = 1; i < units.size(); ++i) absl::StrAppend(&list, i + 1 == units.size() ? " or " : ", ", units[i]);
  return absl::StrCat("is it in ", list, "?");
}

}  // namespace

PlausibilityReport CheckPlausibility(const RunConfig& config, const Recording& recording,
                                     const PlausibilityOptions& options) {
  PlausibilityReport report;
  for (const ChannelConfig& channel : config.channels) {
    absl::StatusOr<UnitConversion> conversion = ParseUnit(channel.unit);
    if (!conversion.ok()) continue;
    const QuantityRange* range = RangeOf(conversion->quantity);
    const int column = recording.ChannelIndex(channel.name);
    if (range == nullptr || column < 0) continue;
    std::vector<double> values;
    for (double v : recording.columns[column]) {
      if (!std::isnan(v)) values.push_back(v);
    }
    if (values.empty()) continue;
    const bool gauge = channel.gauge && conversion->quantity == Quantity::kPressure;
    const double offset = gauge ? config.ambient_pressure_pa : 0.0;
    auto si = [&](double raw) { return conversion->ToSi(raw) + offset; };
    const std::string absolute = gauge ? " absolute" : "";

    PlausibilityWarning w;
    w.channel = channel.name;
    w.unit = channel.unit;
    // The middle sample (the upper of the two middle ones for an even count); every unit's
    // scale is positive, so the median in SI is the SI of the median.
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    const double median = values[values.size() / 2];
    if (const double median_si = si(median); median_si < range->min_si || median_si > range->max_si) {
      w.statistic = "median";
      w.value = median;
      w.value_si = median_si;
      w.expected_min_si = range->min_si;
      w.expected_max_si = range->max_si;
      for (double v : values) w.samples_outside += si(v) < range->min_si || si(v) > range->max_si ? 1 : 0;
      w.likely_units = LikelyUnits(*range, channel.unit, median, offset, range->min_si, range->max_si);
      w.message = absl::StrFormat(
          "channel %s declared in %s%s has median %g %s (%g %s%s), outside the plausible %s range %g to %g %s "
          "(%g to %g %s%s): %s",
          channel.name, channel.unit, gauge ? " (gauge)" : "", median, channel.unit, median_si, range->si_unit, absolute,
          QuantityName(conversion->quantity), range->min_si, range->max_si, range->si_unit,
          conversion->FromSi(range->min_si - offset), conversion->FromSi(range->max_si - offset), channel.unit,
          gauge ? " gauge" : "", Question(w.likely_units));
    } else if (!std::isnan(range->impossible_below_si)) {
      const double bound = range->impossible_below_si;
      const double minimum = *std::min_element(values.begin(), values.end());
      if (si(minimum) >= bound) continue;
      w.statistic = "minimum";
      w.value = minimum;
      w.value_si = si(minimum);
      w.expected_min_si = bound;
      w.expected_max_si = INFINITY;
      for (double v : values) w.samples_outside += si(v) < bound ? 1 : 0;
      w.likely_units = LikelyUnits(*range, channel.unit, minimum, offset, bound, INFINITY);
      std::string question = Question(w.likely_units);
      // No pressure unit makes a negative value positive; a gauge declaration may.
      if (conversion->quantity == Quantity::kPressure && !gauge &&
          conversion->ToSi(minimum) + config.ambient_pressure_pa >= bound) {
        question = "is it a gauge pressure (\"gauge\": true)?";
      }
      w.message = absl::StrFormat("channel %s declared in %s%s has %d of %d samples below %s, %g %s%s (minimum %g %s): %s",
                                  channel.name, channel.unit, gauge ? " (gauge)" : "", w.samples_outside, values.size(),
                                  conversion->quantity == Quantity::kPressure ? "vacuum" : "absolute zero", bound,
                                  range->si_unit, absolute, minimum, channel.unit, question);
    } else {
      continue;
    }
    if (static_cast<int>(report.warnings.size()) < options.max_warnings) {
      report.warnings.push_back(std::move(w));
    } else {
      ++report.channels_not_shown;
    }
  }
  return report;
}

std::vector<std::string> PlausibilityLines(const PlausibilityReport& report) {
  std::vector<std::string> lines;
  for (const PlausibilityWarning& w : report.warnings) lines.push_back(w.message);
  if (report.channels_not_shown > 0) {
    lines.push_back(absl::StrCat(report.channels_not_shown, " more channel", report.channels_not_shown == 1 ? "" : "s",
                                 " look implausible too"));
  }
  return lines;
}

}  // namespace hotfire::formats
