#include "hotfire/tune/tuner.h"

#include <cmath>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "gtest/gtest.h"
#include "hotfire/formats/run_config_json.h"
#include "hotfire/run_length.h"
#include "hotfire/run_monitor.h"
#include "hotfire/tune/tune_report.h"
#include "hotfire/tune/tuned_config.h"
#include "tune/synthetic.h"

namespace hotfire::tune {
namespace {

using testing_support::NoiseRecording;
using testing_support::SignalConfig;

// A small grid, so that a test tunes in about a second.
TuneOptions SmallOptions(double target) {
  TuneOptions o;
  o.target_false_alarms_per_hour = target;
  o.t_det_grid = {0.5, 1.0, 2.0};
  o.theta_s_grid = {0.2, 0.5};
  o.alpha_grid = {0.97};
  o.bootstrap_replicates = 8;
  o.injections = 20;
  return o;
}

TEST(TunerTest, TunedConfigRoundTripsThroughTheLoader) {
  const RunConfig base = SignalConfig();
  const std::string base_json = formats::RunConfigToJson(base);
  const std::vector<Recording> recordings = {NoiseRecording(180'000, 0.3, 1)};
  const std::vector<std::string> names = {"noise.csv"};
  const TuneResult result = *Tune(base, recordings, names, SmallOptions(10.0));
  ASSERT_EQ(result.detectors.size(), 2u);
  for (const DetectorTuning& t : result.detectors) {
    ASSERT_TRUE(t.tuned) << t.name << ": " << t.refusal << t.skip_reason;
    EXPECT_LE(t.promised_rate_per_hour, 10.0 * (1 + 1e-9)) << t.name;
    EXPECT_GE(t.calibration_factor, 1.0);
    EXPECT_LE(t.bootstrap_low, t.bootstrap_high);
    EXPECT_TRUE(t.theory_based) << "0.05 h of data is shorter than 1 / (10 per hour)";
  }
  const std::string tuned = *TunedConfigJson(base_json, "base.json", result);
  const RunConfig loaded = *formats::ParseRunConfigJson(tuned, "tuned.json");
  ASSERT_TRUE(RunMonitor::Create(loaded).ok());
  for (const DetectorTuning& t : result.detectors) {
    const DetectorConfig& d = loaded.detectors[t.index];
    EXPECT_EQ(d.name, t.name);
    EXPECT_EQ(d.delta.method, DeltaMethod::kStandardDeviation);
    EXPECT_EQ(d.delta.t_det, t.delta.t_det);
    EXPECT_EQ(d.delta.theta_samples, t.delta.theta_samples);
    EXPECT_EQ(d.delta.alpha, t.delta.alpha);
    EXPECT_EQ(d.delta.floor, t.delta.floor);
    EXPECT_EQ(d.cusum.lambda, t.cusum.lambda);
  }
  // The rest of the base is untouched.
  EXPECT_EQ(loaded.channels[0].name, "x");
  EXPECT_EQ(std::get<SignalResidualConfig>(loaded.detectors[0].kind).reference.reference_samples, 100);
  // Reports name every detector.
  const std::string md = ReportMarkdown(result, {"base.json", names, 1.0});
  const std::string json = ReportJson(result, {"base.json", names, 1.0});
  for (const DetectorTuning& t : result.detectors) {
    EXPECT_TRUE(absl::StrContains(md, "## " + t.name));
    EXPECT_TRUE(absl::StrContains(json, "\"name\": \"" + t.name + "\"")) << json;
  }
}

TEST(TunerTest, ChosenLambdaIsTheTheorysForTheCalibratedTargetOrTheDatas) {
  const RunConfig base = SignalConfig();
  const std::vector<Recording> recordings = {NoiseRecording(180'000, 0.0, 2)};
  const std::vector<std::string> names = {"white.csv"};
  const TuneResult result = *Tune(base, recordings, names, SmallOptions(5.0));
  for (const DetectorTuning& t : result.detectors) {
    ASSERT_TRUE(t.tuned) << t.refusal;
    EXPECT_EQ(t.cusum.lambda, std::max(t.lambda_theory, t.lambda_data));
    const double lambda = *LambdaForFalseAlarmRate(5.0 / t.calibration_factor, 1000.0, t.delta.t_det, t.variance_ratio);
    EXPECT_EQ(t.lambda_theory, lambda);
  }
}

TEST(TunerTest, KeepHoldsTheGivenValues) {
  RunConfig base = SignalConfig();
  base.detectors[0].cusum.lambda = 40.0;
  base.detectors[0].delta.t_det = 1.0;
  const std::vector<Recording> recordings = {NoiseRecording(120'000, 0.2, 3)};
  const std::vector<std::string> names = {"n.csv"};
  TuneOptions o = SmallOptions(10.0);
  o.keep = {"x_signal:lambda", "x_signal:t_det"};
  const TuneResult result = *Tune(base, recordings, names, o);
  ASSERT_TRUE(result.detectors[0].tuned) << result.detectors[0].refusal;
  EXPECT_EQ(result.detectors[0].cusum.lambda, 40.0);
  EXPECT_EQ(result.detectors[0].delta.t_det, 1.0);
}

TEST(TunerTest, RefusesTooFewArmedSamplesNamingDetectorAndDataNeeded) {
  RunConfig base = SignalConfig();
  base.arming = {{0, "", false}, {15'000'000'000, "", true}};
  const std::vector<Recording> recordings = {NoiseRecording(40'000, 0.2, 4)};  // 40 s, armed from 15 s
  const std::vector<std::string> names = {"short.csv"};
  const TuneResult result = *Tune(base, recordings, names, SmallOptions(10.0));
  EXPECT_TRUE(result.AnyRefused());
  const DetectorTuning& t = result.detectors[0];
  EXPECT_FALSE(t.tuned);
  EXPECT_TRUE(absl::StrContains(t.refusal, "detector 'x_signal'")) << t.refusal;
  EXPECT_TRUE(absl::StrContains(t.refusal, "at least 30 s are needed")) << t.refusal;
}

TEST(TunerTest, RefusesATargetFarBelowWhatTheDataResolve) {
  const RunConfig base = SignalConfig();
  const std::vector<Recording> recordings = {NoiseRecording(60'000, 0.2, 5)};
  const std::vector<std::string> names = {"minute.csv"};
  const TuneResult result = *Tune(base, recordings, names, SmallOptions(1e-3));
  const DetectorTuning& t = result.detectors[0];
  EXPECT_FALSE(t.tuned);
  // ~0.016 h armed resolve 10 / 0.016 = 630 per hour; 1e-3 is > 1000 times below.
  EXPECT_TRUE(absl::StrContains(t.refusal, "Needs at least 10 h of armed fault-free data")) << t.refusal;
}

// A passthrough of a channel far from 0 (5e5 Pa about a delta of ~100 Pa): the sums run away at
// every lambda, so the data refuse every candidate.
TEST(TunerTest, RefusesWhenNoSettingMeetsTheTargetOnTheData) {
  RunConfig base = SignalConfig();
  std::get<PassthroughResidualConfig>(base.detectors[1].kind).channel = "x";
  const std::vector<Recording> recordings = {NoiseRecording(120'000, 0.2, 8)};
  const std::vector<std::string> names = {"offset.csv"};
  const TuneResult result = *Tune(base, recordings, names, SmallOptions(10.0));
  EXPECT_TRUE(result.detectors[0].tuned) << result.detectors[0].refusal;
  const DetectorTuning& t = result.detectors[1];
  EXPECT_FALSE(t.tuned);
  EXPECT_TRUE(absl::StartsWith(t.refusal, "detector 'x_pass': no setting meets 10 false alarms per hour on these data"))
      << t.refusal;
}

TEST(TunerTest, OptionErrorsNameTheField) {
  const RunConfig base = SignalConfig();
  const std::vector<Recording> recordings = {NoiseRecording(1000, 0.0, 6)};
  const std::vector<std::string> names = {"r.csv"};
  TuneOptions o = SmallOptions(0.0);
  EXPECT_EQ(Tune(base, recordings, names, o).status(),
            absl::InvalidArgumentError("target_false_alarms_per_hour: must be > 0 and finite, got 0"));
  o = SmallOptions(1.0);
  o.keep = {"lamda"};
  const absl::Status keep = Tune(base, recordings, names, o).status();
  EXPECT_EQ(keep.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StartsWith(keep.message(), "keep: 'lamda' is not one of t_det, lambda")) << keep;
}

TEST(TunerTest, SkipsRedlinesAndGroups) {
  RunConfig base = SignalConfig();
  DetectorConfig redline;
  redline.name = "x_redline";
  redline.kind = RedlineConfig{"x", 0.0, 1e6};
  base.detectors.push_back(redline);
  const std::vector<Recording> recordings = {NoiseRecording(60'000, 0.0, 7)};
  const std::vector<std::string> names = {"r.csv"};
  const TuneResult result = *Tune(base, recordings, names, SmallOptions(100.0));
  EXPECT_FALSE(result.detectors[2].tuned);
  EXPECT_EQ(result.detectors[2].skip_reason, "a redline decides by its own rule: it has no CUSUM to tune");
}

}  // namespace
}  // namespace hotfire::tune
