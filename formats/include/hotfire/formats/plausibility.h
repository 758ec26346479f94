// Plausibility of a loaded run: does each channel's data look like the unit its configuration
// declares? A pressure recorded in Pa from a channel declared in bar reads 1e5 times too large
// and every model-based residual is then meaningless, yet nothing fails: this catches it before
// the run is trusted. Advisory only: callers print the warnings and go on.
//
// Per channel with a physical unit (units.h: pressure, mass flow, volume flow, temperature), in
// the configuration's order, at most one warning, from the first of these that holds:
//   1. the median of its valid (non-NaN) samples, in SI (gauge pressures with the run's ambient
//      pressure added), is outside the quantity's plausible range below;
//   2. some samples are physically impossible: an absolute pressure below 0 Pa, a temperature
//      below 0 K.
// Each warning names the channel, the value in the declared unit and in SI, the range expected,
// and the other units of the same quantity (or, for a pressure below vacuum, a gauge
// declaration) under which the value would have been plausible ("is it in Pa?").
//
// Plausible ranges, in SI, wide enough for any rocket-engine test bench (cryogenic propellants
// to combustion gas, a water circuit to a main feed line):
//   pressure (absolute)  100 Pa .. 1e8 Pa (1000 bar)
//   mass flow            -1 kg/s .. 5000 kg/s        (a little below 0: a flow meter's zero)
//   volume flow          -1e-3 m3/s .. 5 m3/s
//   temperature          1 K .. 4000 K
// Channels missing from the recording, with an unknown unit, or with no valid sample are
// skipped (the run's own checks report those).
//
// A recording read in blocks (hotfire detect streams it) goes through PlausibilityAccumulator,
// which holds a bounded, evenly spaced subsample of each channel for the median and counts the
// rest exactly (samples outside, minimum): the median is exact up to `max_kept_per_channel` valid
// samples and, past that, the median of every k-th sample (k doubling as the run grows), which
// for a unit error off by 10^3 or 10^5 gives the same answer. CheckPlausibility on a whole
// Recording keeps every sample, so it is exact. Thread-compatible.
#ifndef HOTFIRE_FORMATS_PLAUSIBILITY_H_
#define HOTFIRE_FORMATS_PLAUSIBILITY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "hotfire/recording.h"
#include "hotfire/run_config.h"
#include "hotfire/units.h"

namespace hotfire::formats {

struct PlausibilityWarning {
  std::string channel;
  std::string statistic;     // "median", or "minimum" for impossible samples
  double value = 0;          // the statistic in the channel's declared unit
  std::string unit;          // the declared unit
  double value_si = 0;       // the statistic in SI (absolute for a gauge pressure)
  double expected_min_si = 0;  // the plausible (or, for "minimum", the possible) range in SI
  double expected_max_si = 0;
  int64_t samples_outside = 0;             // valid samples outside that range
  std::vector<std::string> likely_units;   // other declarations that would fit, likeliest first
  std::string message;  // one line: "channel p1 declared in bar has median 4.1e+06 bar ... is it in Pa?"
};

struct PlausibilityReport {
  std::vector<PlausibilityWarning> warnings;  // at most PlausibilityOptions::max_warnings
  int64_t channels_not_shown = 0;             // further channels that would have warned
};

struct PlausibilityOptions {
  int max_warnings = 8;
};

PlausibilityReport CheckPlausibility(const RunConfig& config, const Recording& recording,
                                     const PlausibilityOptions& options = {});

class PlausibilityAccumulator {
 public:
  // `channel_names`: the recording's columns, in order (RecordingReader::channel_names()).
  PlausibilityAccumulator(const RunConfig& config, const std::vector<std::string>& channel_names,
                          int64_t max_kept_per_channel = 1 << 16);
  // The next samples: one column per recording channel, all the same length (SampleBlock's or
  // Recording's columns).
  void Add(const std::vector<std::vector<double>>& columns);
  PlausibilityReport Report(const PlausibilityOptions& options = {}) const;

 private:
  // One channel with a physical unit found in the recording, and its running statistics in SI.
  struct Channel {
    ChannelConfig config;
    size_t column = 0;           // in the recording
    double offset_si = 0;        // the ambient pressure of a gauge pressure, else 0
    double min_si = 0, max_si = 0, impossible_below_si = 0;  // the quantity's ranges (NaN: none)
    UnitConversion conversion;
    int64_t valid = 0;
    double minimum = 0;          // of the valid samples, declared unit
    int64_t outside_range = 0;   // valid samples outside [min_si, max_si]
    int64_t impossible = 0;      // valid samples below impossible_below_si
    std::vector<double> kept;    // every stride-th valid sample, declared unit
    int64_t stride = 1;
    int64_t until_next_kept = 0;
  };
  double ambient_pressure_pa_;
  std::vector<Channel> channels_;
  int64_t max_kept_;
};

// The lines to show a person: every warning's message, then "N more channels look implausible"
// when some were not shown.
std::vector<std::string> PlausibilityLines(const PlausibilityReport& report);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_PLAUSIBILITY_H_
