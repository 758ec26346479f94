#include "hotfire/formats/auto_fields.h"

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "hotfire/formats/run_config_json.h"

namespace hotfire::formats {
namespace {

constexpr char kBase[] = R"({
  "channels": [{"name": "x", "unit": ""}],
  "detectors": [
    {"name": "a", "signal": {"channel": "x"}, "delta": {"t_det": "auto", "theta": {"samples": 50}, "alpha": "auto"},
     "cusum": {"threshold_factor": "auto", "episode_merge_gap_s": 0.5}},
    {"name": "b", "rls": {"inlet_pressure": "x", "mass_flow": "x", "forgettingFactor": "auto",
                          "reference": {"window": "auto"}}, "delta": {"tDet": 2}}
  ]
})";

TEST(AutoFieldsTest, FindsEveryAutoWithItsDetectorFieldAndPathAndTakesItOut) {
  absl::StatusOr<StrippedConfig> stripped = StripAutoFields(kBase, "base.json");
  ASSERT_TRUE(stripped.ok()) << stripped.status();
  ASSERT_EQ(stripped->autos.size(), 5u);
  std::vector<std::string> seen;
  for (const AutoField& a : stripped->autos) seen.push_back(a.detector_name + ":" + a.field + "@" + a.path);
  EXPECT_THAT(seen, ::testing::UnorderedElementsAre(
                        "a:t_det@detectors[0].delta.t_det", "a:alpha@detectors[0].delta.alpha",
                        "a:lambda@detectors[0].cusum.threshold_factor", "b:forgetting_factor@detectors[1].rls.forgettingFactor",
                        "b:reference@detectors[1].rls.reference.window"));
  // What is left is a run configuration, every other value kept.
  absl::StatusOr<RunConfig> config = ParseRunConfigJson(stripped->json, "stripped");
  ASSERT_TRUE(config.ok()) << config.status();
  EXPECT_EQ(config->detectors[0].delta.theta_samples, 50);
  EXPECT_EQ(config->detectors[0].delta.t_det, DeltaConfig{}.t_det);  // the default until tuned
  EXPECT_EQ(config->detectors[0].cusum.episode_merge_gap_ns, 500'000'000);
  EXPECT_EQ(config->detectors[1].delta.t_det, 2.0);
}

// A base configuration written before v1's rename ("lambda") is tuned as it was: `hotfire tune`
// strips the text as given, so the old key and the camelCase one are tune's field too.
TEST(AutoFieldsTest, TheCusumFactorIsFoundUnderEachOfItsKeys) {
  for (const std::string key : {"threshold_factor", "thresholdFactor", "lambda"}) {
    const std::string text = R"({"detectors": [{"name": "a", "cusum": {")" + key + R"(": "auto"}}]})";
    absl::StatusOr<StrippedConfig> stripped = StripAutoFields(text, "x.json");
    ASSERT_TRUE(stripped.ok()) << key << ": " << stripped.status();
    ASSERT_EQ(stripped->autos.size(), 1u) << key;
    EXPECT_EQ(stripped->autos[0].field, "lambda");
    EXPECT_EQ(stripped->autos[0].path, "detectors[0].cusum." + key);
  }
}

TEST(AutoFieldsTest, TextWithoutAutoIsReturnedAsGiven) {
  const std::string text = R"({"detectors": [{"name": "a", "delta": {"t_det": 3}}]})";
  absl::StatusOr<StrippedConfig> stripped = StripAutoFields(text, "x.json");
  ASSERT_TRUE(stripped.ok());
  EXPECT_EQ(stripped->json, text);
  EXPECT_TRUE(stripped->autos.empty());
}

TEST(AutoFieldsTest, AutoWhereTuneChoosesNothingNamesTheField) {
  EXPECT_EQ(StripAutoFields(R"({"detectors": [{"name": "a", "delta": {"guard": "auto"}}]})", "x.json").status().message(),
            "x.json: detectors[0].delta.guard: \"auto\" is only for delta.t_det, delta.theta, delta.alpha, "
            "delta.floor, cusum.threshold_factor, rls.forgetting_factor and rls.reference.window");
  // A channel may be called "auto": rls's channel names are not judged here.
  EXPECT_TRUE(
      StripAutoFields(R"({"detectors": [{"name": "a", "rls": {"inlet_pressure": "auto"}}]})", "x.json").ok());
}

TEST(AutoFieldsTest, DetectRefusesAnUntunedConfigurationNamingTheFirstAuto) {
  EXPECT_EQ(ParseRunConfigJson(kBase, "base.json").status().message(),
            "base.json: detectors[0].cusum.threshold_factor: \"auto\" is chosen by `hotfire tune` (docs/tuning.md): tune this "
            "configuration first, or give a value");
}

}  // namespace
}  // namespace hotfire::formats
