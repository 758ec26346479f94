#include "hotfire/formats/plausibility.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::formats {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

// A run of the given channels (name, unit, gauge) and a recording with one column for each.
struct TestRun {
  RunConfig config;
  Recording recording;

  TestRun& Channel(const std::string& name, const std::string& unit, std::vector<double> values, bool gauge = false) {
    ChannelConfig c;
    c.name = name;
    c.unit = unit;
    c.gauge = gauge;
    config.channels.push_back(c);
    recording.channel_names.push_back(name);
    if (recording.time_ns.empty()) {
      for (size_t i = 0; i < values.size(); ++i) recording.time_ns.push_back(static_cast<int64_t>(i) * 1'000'000);
    }
    recording.columns.push_back(std::move(values));
    return *this;
  }
};

TEST(PlausibilityTest, PascalsDeclaredAsBarAreNamedWithTheirMedianAndTheLikelyUnit) {
  TestRun run;
  run.Channel("p_inlet", "bar", {3.9e6, 4.1e6, 4.0e6});  // 40 bar, written in Pa
  const PlausibilityReport report = CheckPlausibility(run.config, run.recording);
  ASSERT_EQ(report.warnings.size(), 1u);
  const PlausibilityWarning& w = report.warnings[0];
  EXPECT_EQ(w.channel, "p_inlet");
  EXPECT_EQ(w.statistic, "median");
  EXPECT_EQ(w.value, 4.0e6);
  EXPECT_DOUBLE_EQ(w.value_si, 4.0e11);  // 4e6 bar x 1e5 Pa/bar
  EXPECT_EQ(w.expected_min_si, 100);
  EXPECT_EQ(w.expected_max_si, 1e8);
  EXPECT_EQ(w.samples_outside, 3);
  // Pa: 4e6 Pa, plausible; kPa: 4e9 Pa, MPa: 4e12 Pa, psi: 2.8e10 Pa, all above 1e8 Pa.
  EXPECT_THAT(w.likely_units, ElementsAre("Pa"));
  EXPECT_EQ(w.message,
            "channel p_inlet declared in bar has median 4e+06 bar (4e+11 Pa), outside the plausible pressure range "
            "100 to 1e+08 Pa (0.001 to 1000 bar): is it in Pa?");
  EXPECT_EQ(report.channels_not_shown, 0);
}

TEST(PlausibilityTest, PlausibleChannelsAndNonPhysicalUnitsGiveNoWarning) {
  TestRun run;
  run.Channel("p1", "bar", {40, 41, 39})
      .Channel("q", "kg/s", {1.2, 1.3, 1.1})
      .Channel("T", "degC", {15, 16, 17})
      .Channel("v", "V", {1e12, 1e12, 1e12})     // "other": no range
      .Channel("raw", "", {-1e30, 0, 1e30});     // no unit: no range
  EXPECT_THAT(CheckPlausibility(run.config, run.recording).warnings, IsEmpty());
}

TEST(PlausibilityTest, BarDeclaredAsPascalsListsEveryFittingUnitNearestToTenBarFirst) {
  TestRun run;
  run.Channel("p2", "Pa", {40, 41, 39});  // median 40 Pa, below 100 Pa
  const PlausibilityReport report = CheckPlausibility(run.config, run.recording);
  ASSERT_EQ(report.warnings.size(), 1u);
  // |ln(x / 1e6 Pa)|: psi 40 x 6894.76 = 2.76e5 -> 1.29; bar 4e6 -> 1.39; kPa 4e4 -> 3.22;
  // MPa 4e7 -> 3.69.
  EXPECT_THAT(report.warnings[0].likely_units, ElementsAre("psi", "bar", "kPa", "MPa"));
  EXPECT_EQ(report.warnings[0].value, 40);
  EXPECT_NE(report.warnings[0].message.find(": is it in psi, bar, kPa or MPa?"), std::string::npos)
      << report.warnings[0].message;
}

TEST(PlausibilityTest, TheMedianOfAnEvenCountIsTheUpperMiddleSample) {
  TestRun run;
  run.Channel("q", "kg/s", {9000, 6000, 8000, 7000});  // sorted 6000 7000 [8000] 9000, above 5000 kg/s
  const PlausibilityReport report = CheckPlausibility(run.config, run.recording);
  ASSERT_EQ(report.warnings.size(), 1u);
  EXPECT_EQ(report.warnings[0].value, 8000);
  EXPECT_EQ(report.warnings[0].samples_outside, 4);
  EXPECT_THAT(report.warnings[0].likely_units, ElementsAre("g/s"));  // 8 kg/s
}

TEST(PlausibilityTest, TemperaturesBelowAbsoluteZeroAreCountedWithTheirMinimum) {
  TestRun run;
  run.Channel("T", "K", {20, -5, 25, -1});  // median 20 K is plausible (liquid hydrogen); -5 K is not
  const PlausibilityReport report = CheckPlausibility(run.config, run.recording);
  ASSERT_EQ(report.warnings.size(), 1u);
  const PlausibilityWarning& w = report.warnings[0];
  EXPECT_EQ(w.statistic, "minimum");
  EXPECT_EQ(w.value, -5);
  EXPECT_EQ(w.samples_outside, 2);
  EXPECT_THAT(w.likely_units, ElementsAre("degC"));  // -5 degC = 268.15 K
  EXPECT_EQ(w.message,
            "channel T declared in K has 2 of 4 samples below absolute zero, 0 K (minimum -5 K): is it in degC?");
}

TEST(PlausibilityTest, AnAbsolutePressureBelowVacuumAsksWhetherItIsGauge) {
  TestRun run;
  run.Channel("p2", "bar", {0.2, -0.5, 0.3});  // -0.5 bar absolute is impossible; gauge: 0.51 bar absolute
  const PlausibilityReport report = CheckPlausibility(run.config, run.recording);
  ASSERT_EQ(report.warnings.size(), 1u);
  EXPECT_EQ(report.warnings[0].samples_outside, 1);
  EXPECT_EQ(report.warnings[0].message,
            "channel p2 declared in bar has 1 of 3 samples below vacuum, 0 Pa (minimum -0.5 bar): is it a gauge "
            "pressure (\"gauge\": true)?");
  // Declared gauge, the same data is plausible: -0.5 bar + 1.01325 bar > 0.
  TestRun gauge;
  gauge.Channel("p2", "bar", {0.2, -0.5, 0.3}, /*gauge=*/true);
  EXPECT_THAT(CheckPlausibility(gauge.config, gauge.recording).warnings, IsEmpty());
}

TEST(PlausibilityTest, AGaugePressureIsJudgedWithTheAmbientPressureAdded) {
  TestRun run;
  run.Channel("p1", "bar", {4e6, 4e6, 4e6}, /*gauge=*/true);
  run.config.ambient_pressure_pa = 1e5;
  const PlausibilityReport report = CheckPlausibility(run.config, run.recording);
  ASSERT_EQ(report.warnings.size(), 1u);
  EXPECT_DOUBLE_EQ(report.warnings[0].value_si, 4e11 + 1e5);
  // The range in the declared unit is gauge: (100 - 1e5) / 1e5 = -0.999 to (1e8 - 1e5) / 1e5 = 999 bar.
  EXPECT_NE(report.warnings[0].message.find("(-0.999 to 999 bar gauge): is it in Pa?"), std::string::npos)
      << report.warnings[0].message;
}

TEST(PlausibilityTest, NaNSamplesAreIgnoredAndEmptyOrMissingChannelsSkipped) {
  TestRun run;
  run.Channel("p1", "bar", {NAN, NAN, 40})
      .Channel("p2", "bar", {NAN, NAN, NAN});
  ChannelConfig missing;
  missing.name = "not_recorded";
  missing.unit = "bar";
  run.config.channels.push_back(missing);
  EXPECT_THAT(CheckPlausibility(run.config, run.recording).warnings, IsEmpty());
}

TEST(PlausibilityTest, WarningsAreBoundedAndTheRestCounted) {
  TestRun run;
  for (int c = 0; c < 10; ++c) run.Channel("p" + std::to_string(c), "bar", {4e6});
  PlausibilityOptions options;
  options.max_warnings = 3;
  const PlausibilityReport report = CheckPlausibility(run.config, run.recording, options);
  ASSERT_EQ(report.warnings.size(), 3u);
  EXPECT_EQ(report.warnings[0].channel, "p0");
  EXPECT_EQ(report.warnings[2].channel, "p2");
  EXPECT_EQ(report.channels_not_shown, 7);
  const std::vector<std::string> lines = PlausibilityLines(report);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0], report.warnings[0].message);
  EXPECT_EQ(lines[3], "7 more channels look implausible too");
}

// The accumulator fed in blocks, as detect feeds it.
PlausibilityReport InBlocks(const TestRun& run, size_t block, int64_t max_kept) {
  PlausibilityAccumulator accumulator(run.config, run.recording.channel_names, max_kept);
  for (size_t start = 0; start < run.recording.time_ns.size(); start += block) {
    std::vector<std::vector<double>> columns;
    for (const std::vector<double>& column : run.recording.columns) {
      columns.emplace_back(column.begin() + start, column.begin() + std::min(start + block, column.size()));
    }
    accumulator.Add(columns);
  }
  return accumulator.Report();
}

TEST(PlausibilityAccumulatorTest, BlocksWithRoomForEverySampleGiveTheWholeRecordingsReport) {
  TestRun run;
  run.Channel("p_inlet", "bar", {3.9e6, 4.1e6, NAN, 4.0e6, 3.95e6, 4.05e6, 1.0})  // Pa declared as bar
      .Channel("t", "K", {300, -5, 290, 280, 310, 305, 299});                   // two below 0 K
  const PlausibilityReport whole = CheckPlausibility(run.config, run.recording);
  ASSERT_EQ(whole.warnings.size(), 2u);
  for (size_t block : {1u, 2u, 3u, 7u}) {
    const PlausibilityReport blocks = InBlocks(run, block, 64);
    ASSERT_EQ(blocks.warnings.size(), 2u) << block;
    for (size_t i = 0; i < 2; ++i) {
      EXPECT_EQ(blocks.warnings[i].message, whole.warnings[i].message) << block;
      EXPECT_EQ(blocks.warnings[i].samples_outside, whole.warnings[i].samples_outside);
    }
  }
  // By hand: median of the 6 valid p_inlet values {1, 3.9e6, 3.95e6, 4e6, 4.05e6, 4.1e6} is the
  // upper middle one, 4e6; all but 1.0 bar (1e5 Pa) are outside 100 Pa .. 1e8 Pa.
  EXPECT_EQ(whole.warnings[0].value, 4.0e6);
  EXPECT_EQ(whole.warnings[0].samples_outside, 5);
}

TEST(PlausibilityAccumulatorTest, PastItsRoomTheMedianIsOfAnEvenSubsampleAndTheCountsStayExact) {
  // 1000 samples of a pressure in Pa declared as bar, 4e6 + i: kept 16 at most, so the median is
  // of every 64th sample (0, 64, ..., 960; the stride doubles at 16, 32, ... kept samples).
  std::vector<double> values;
  for (int i = 0; i < 1000; ++i) values.push_back(4.0e6 + i);
  TestRun run;
  run.Channel("p", "bar", values);
  const PlausibilityReport report = InBlocks(run, 100, 16);
  ASSERT_EQ(report.warnings.size(), 1u);
  EXPECT_EQ(report.warnings[0].samples_outside, 1000);  // exact, not from the subsample
  // Kept: 0, 64, ..., 960 (16 values); the upper middle is the 9th, 8 * 64 = 512.
  EXPECT_EQ(report.warnings[0].value, 4.0e6 + 512);
}

}  // namespace
}  // namespace hotfire::formats
