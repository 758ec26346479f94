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
  PlausibilityAccumulator accumulator(config, recording.channel_names, std::max<int64_t>(recording.size(), 2));
  accumulator.Add(recording.columns);
  return accumulator.Report(options);
}

PlausibilityAccumulator::PlausibilityAccumulator(const RunConfig& config, const std::vector<std::string>& channel_names,
                                                 int64_t max_kept_per_channel)
    : ambient_pressure_pa_(config.ambient_pressure_pa), max_kept_(std::max<int64_t>(max_kept_per_channel, 2)) {
  for (const ChannelConfig& channel : config.channels) {
    absl::StatusOr<UnitConversion> conversion = ParseUnit(channel.unit);
    if (!conversion.ok()) continue;
    const QuantityRange* range = RangeOf(conversion->quantity);
    const auto column = std::find(channel_names.begin(), channel_names.end(), channel.name);
    if (range == nullptr || column == channel_names.end()) continue;
    Channel c;
    c.config = channel;
    c.column = static_cast<size_t>(column - channel_names.begin());
    c.conversion = *conversion;
    c.offset_si = channel.gauge && conversion->quantity == Quantity::kPressure ? config.ambient_pressure_pa : 0.0;
    c.min_si = range->min_si;
    c.max_si = range->max_si;
    c.impossible_below_si = range->impossible_below_si;
    channels_.push_back(std::move(c));
  }
}

void PlausibilityAccumulator::Add(const std::vector<std::vector<double>>& columns) {
  for (Channel& c : channels_) {
    if (c.column >= columns.size()) continue;
    for (const double v : columns[c.column]) {
      if (std::isnan(v)) continue;
      c.minimum = c.valid == 0 ? v : std::min(c.minimum, v);
      ++c.valid;
      const double si = c.conversion.ToSi(v) + c.offset_si;
      c.outside_range += si < c.min_si || si > c.max_si ? 1 : 0;
      c.impossible += si < c.impossible_below_si ? 1 : 0;  // false for a NaN bound
      if (c.until_next_kept > 0) {
        --c.until_next_kept;
        continue;
      }
      if (static_cast<int64_t>(c.kept.size()) == max_kept_) {  // full: keep every other, twice as sparse from now on
        for (size_t i = 0; 2 * i < c.kept.size(); ++i) c.kept[i] = c.kept[2 * i];
        c.kept.resize((c.kept.size() + 1) / 2);
        c.stride *= 2;
      }
      c.kept.push_back(v);
      c.until_next_kept = c.stride - 1;
    }
  }
}

PlausibilityReport PlausibilityAccumulator::Report(const PlausibilityOptions& options) const {
  PlausibilityReport report;
  for (const Channel& c : channels_) {
    if (c.valid == 0) continue;
    const ChannelConfig& channel = c.config;
    const QuantityRange& range = *RangeOf(c.conversion.quantity);
    const bool gauge = channel.gauge && c.conversion.quantity == Quantity::kPressure;
    const double offset = c.offset_si;
    auto si = [&](double raw) { return c.conversion.ToSi(raw) + offset; };
    const std::string absolute = gauge ? " absolute" : "";

    PlausibilityWarning w;
    w.channel = channel.name;
    w.unit = channel.unit;
    // The middle sample (the upper of the two middle ones for an even count); every unit's
    // scale is positive, so the median in SI is the SI of the median.
    std::vector<double> values = c.kept;
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    const double median = values[values.size() / 2];
    if (const double median_si = si(median); median_si < range.min_si || median_si > range.max_si) {
      w.statistic = "median";
      w.value = median;
      w.value_si = median_si;
      w.expected_min_si = range.min_si;
      w.expected_max_si = range.max_si;
      w.samples_outside = c.outside_range;
      w.likely_units = LikelyUnits(range, channel.unit, median, offset, range.min_si, range.max_si);
      w.message = absl::StrFormat(
          "channel %s declared in %s%s has median %g %s (%g %s%s), outside the plausible %s range %g to %g %s "
          "(%g to %g %s%s): %s",
          channel.name, channel.unit, gauge ? " (gauge)" : "", median, channel.unit, median_si, range.si_unit, absolute,
          QuantityName(c.conversion.quantity), range.min_si, range.max_si, range.si_unit,
          c.conversion.FromSi(range.min_si - offset), c.conversion.FromSi(range.max_si - offset), channel.unit,
          gauge ? " gauge" : "", Question(w.likely_units));
    } else if (!std::isnan(range.impossible_below_si)) {
      const double bound = range.impossible_below_si;
      const double minimum = c.minimum;
      if (si(minimum) >= bound) continue;
      w.statistic = "minimum";
      w.value = minimum;
      w.value_si = si(minimum);
      w.expected_min_si = bound;
      w.expected_max_si = INFINITY;
      w.samples_outside = c.impossible;
      w.likely_units = LikelyUnits(range, channel.unit, minimum, offset, bound, INFINITY);
      std::string question = Question(w.likely_units);
      // No pressure unit makes a negative value positive; a gauge declaration may.
      if (c.conversion.quantity == Quantity::kPressure && !gauge &&
          c.conversion.ToSi(minimum) + ambient_pressure_pa_ >= bound) {
        question = "is it a gauge pressure (\"gauge\": true)?";
      }
      w.message = absl::StrFormat("channel %s declared in %s%s has %d of %d samples below %s, %g %s%s (minimum %g %s): %s",
                                  channel.name, channel.unit, gauge ? " (gauge)" : "", w.samples_outside, c.valid,
                                  c.conversion.quantity == Quantity::kPressure ? "vacuum" : "absolute zero", bound,
                                  range.si_unit, absolute, minimum, channel.unit, question);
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
