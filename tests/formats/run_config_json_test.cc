#include "hotfire/formats/run_config_json.h"

#include <cmath>
#include <string>
#include <variant>

#include "gmock/gmock.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "hotfire/formats/run_config_proto.h"
#include "hotfire/formats/text_file.h"
#include "hotfire/v1/run_config.pb.h"

namespace hotfire::formats {
namespace {

using ::testing::HasSubstr;

constexpr char kChannels[] = R"(
  "channels": [
    {"name": "p_in", "unit": "bar", "gauge": true, "role": "CHANNEL_ROLE_INLET_PRESSURE"},
    {"name": "p_out", "unit": "Pa", "role": "CHANNEL_ROLE_OUTLET_PRESSURE"},
    {"name": "q", "unit": "kg/s", "role": "CHANNEL_ROLE_MASS_FLOW"},
    {"name": "t_in", "unit": "K", "role": "CHANNEL_ROLE_TEMPERATURE"},
    {"name": "vib", "unit": "g"}
  ])";

// A run configuration with the given detectors (a JSON array body) and the channels above.
std::string RunJson(const std::string& detectors, const std::string& extra = "") {
  return std::string("{\"run_id\": \"r1\", \"sample_rate_hz\": 1000,") + kChannels +
         ", \"detectors\": [" + detectors + "]" + extra + "}";
}

RunConfig ParseOk(const std::string& json) {
  absl::StatusOr<RunConfig> config = ParseRunConfigJson(json, "test.json");
  EXPECT_TRUE(config.ok()) << config.status();
  return config.ok() ? *config : RunConfig{};
}

void ExpectInvalid(const std::string& json, const std::string& message) {
  absl::StatusOr<RunConfig> config = ParseRunConfigJson(json, "test.json");
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(config.status().message()), message);
}

// core -> proto -> JSON text -> core -> proto must give the same message: nothing is lost or
// changed on the way through the file format.
void ExpectRoundTrip(const RunConfig& config) {
  const hotfire::v1::RunConfig first = RunConfigToProto(config);
  absl::StatusOr<RunConfig> reparsed = ParseRunConfigJson(RunConfigToJson(config), "round_trip.json");
  ASSERT_TRUE(reparsed.ok()) << reparsed.status();
  const hotfire::v1::RunConfig second = RunConfigToProto(*reparsed);
  std::string diff;
  google::protobuf::util::MessageDifferencer differencer;
  differencer.ReportDifferencesToString(&diff);
  EXPECT_TRUE(differencer.Compare(first, second)) << diff;
}

TEST(RunConfigJsonTest, ReadsChannelsAndRunFields) {
  const RunConfig config = ParseOk(RunJson("", R"(, "ambient_pressure_pa": 95000)"));
  EXPECT_EQ(config.run_id, "r1");
  EXPECT_EQ(config.sample_rate_hz, 1000.0);
  EXPECT_EQ(config.ambient_pressure_pa, 95000.0);
  ASSERT_EQ(config.channels.size(), 5u);
  EXPECT_EQ(config.channels[0].name, "p_in");
  EXPECT_EQ(config.channels[0].unit, "bar");
  EXPECT_TRUE(config.channels[0].gauge);
  EXPECT_EQ(config.channels[0].role, ChannelRole::kInletPressure);
  EXPECT_EQ(config.channels[1].role, ChannelRole::kOutletPressure);
  EXPECT_FALSE(config.channels[1].gauge);
  EXPECT_EQ(config.channels[2].role, ChannelRole::kMassFlow);
  EXPECT_EQ(config.channels[3].role, ChannelRole::kTemperature);
  EXPECT_EQ(config.channels[4].role, ChannelRole::kOther);  // role omitted: UNSPECIFIED = other
}

TEST(RunConfigJsonTest, OmittedFieldsTakeTheCoreDefaults) {
  const RunConfig config = ParseOk(R"({"detectors": [{"name": "s", "signal": {"channel": "x"}}]})");
  const RunConfig defaults;
  EXPECT_EQ(config.sample_rate_hz, defaults.sample_rate_hz);
  EXPECT_EQ(config.ambient_pressure_pa, defaults.ambient_pressure_pa);
  ASSERT_EQ(config.detectors.size(), 1u);
  const DetectorConfig& d = config.detectors[0];
  const DeltaConfig delta_defaults;
  EXPECT_EQ(d.delta.method, DeltaMethod::kStandardDeviation);
  EXPECT_EQ(d.delta.theta_samples, delta_defaults.theta_samples);
  EXPECT_EQ(d.delta.t_det, 3.0);
  EXPECT_EQ(d.delta.alpha, 0.97);
  EXPECT_EQ(d.cusum.lambda, 2.0);
  const auto& signal = std::get<SignalResidualConfig>(d.kind);
  EXPECT_EQ(signal.reference.kind, ReferenceKind::kRollingMean);
  EXPECT_EQ(signal.reference.reference_samples, 1000);
}

TEST(RunConfigJsonTest, ReadsSignalDetectorWithCalibrationReference) {
  const RunConfig config = ParseOk(RunJson(R"({
    "name": "vib_sig",
    "signal": {"channel": "vib", "reference": {"kind": "REFERENCE_KIND_CALIBRATION_MEAN",
                                                "window": {"samples": 200}, "skip": {"seconds": 0.25}}},
    "delta": {"method": "DELTA_METHOD_MAX_ABS", "theta": {"samples": 10}, "t_det": 1, "alpha": 0,
              "guard": {"samples": 3}, "floor": 0.5, "freeze_while_flagged": true,
              "holdoff": {"seconds": 0.02}, "calibration": {"samples": 4000}},
    "cusum": {"threshold_factor": 7, "restart_after_detection": true, "episode_merge_gap_s": 0.25}
  })"));
  ASSERT_EQ(config.detectors.size(), 1u);
  const DetectorConfig& d = config.detectors[0];
  EXPECT_EQ(d.name, "vib_sig");
  const auto& signal = std::get<SignalResidualConfig>(d.kind);
  EXPECT_EQ(signal.channel, "vib");
  EXPECT_EQ(signal.reference.kind, ReferenceKind::kCalibrationMean);
  EXPECT_EQ(signal.reference.reference_samples, 200);
  EXPECT_EQ(signal.reference.reference_skip_samples, 250);  // 0.25 s * 1000 Hz
  EXPECT_EQ(d.delta.method, DeltaMethod::kMaxAbs);
  EXPECT_EQ(d.delta.theta_samples, 10);
  EXPECT_EQ(d.delta.t_det, 1.0);
  EXPECT_EQ(d.delta.alpha, 0.0);  // explicitly 0, not the default 0.97
  EXPECT_EQ(d.delta.guard_samples, 3);
  EXPECT_EQ(d.delta.floor, 0.5);
  EXPECT_TRUE(d.delta.freeze_while_flagged);
  EXPECT_EQ(d.delta.holdoff_samples, 20);
  EXPECT_EQ(d.delta.calibration_samples, 4000);
  EXPECT_EQ(d.cusum.lambda, 7.0);
  EXPECT_TRUE(d.cusum.restart_after_detection);
  EXPECT_EQ(d.cusum.episode_merge_gap_ns, 250'000'000);
  ExpectRoundTrip(config);
}

TEST(RunConfigJsonTest, ReadsPassthroughDetector) {
  const RunConfig config = ParseOk(RunJson(R"({
    "name": "external", "passthrough": {"channel": "vib"},
    "delta": {"method": "DELTA_METHOD_FIXED", "fixed_delta": 0.125}})"));
  const DetectorConfig& d = config.detectors.at(0);
  EXPECT_EQ(std::get<PassthroughResidualConfig>(d.kind).channel, "vib");
  EXPECT_EQ(d.delta.method, DeltaMethod::kFixed);
  EXPECT_EQ(d.delta.fixed_delta, 0.125);
  ExpectRoundTrip(config);
}

TEST(RunConfigJsonTest, ReadsRlsDetectorAcceptingCamelCaseNames) {
  const RunConfig config = ParseOk(RunJson(R"({
    "name": "rls", "rls": {"inletPressure": "p_in", "massFlow": "q",
      "outletPressureConstantPa": 100000, "forgettingFactor": 0.99, "initialC": 0.002,
      "initialCovariance": 4, "minRegressor": 1e-3, "maxCovariance": 50,
      "reference": {"window": {"seconds": 0.5}}}})"));
  const auto& rls = std::get<RlsResidualConfig>(config.detectors.at(0).kind);
  EXPECT_EQ(rls.inlet_pressure, "p_in");
  EXPECT_EQ(rls.outlet_pressure, "");
  EXPECT_EQ(rls.outlet_pressure_constant_pa, 100000.0);
  EXPECT_EQ(rls.mass_flow, "q");
  EXPECT_EQ(rls.forgetting_factor, 0.99);
  EXPECT_EQ(rls.initial_c, 0.002);
  EXPECT_EQ(rls.initial_covariance, 4.0);
  EXPECT_EQ(rls.min_regressor, 1e-3);
  EXPECT_EQ(rls.max_covariance, 50.0);
  EXPECT_EQ(rls.reference.reference_samples, 500);
  ExpectRoundTrip(config);
}

TEST(RunConfigJsonTest, RlsOmittedTuningTakesCoreDefaults) {
  const RunConfig config =
      ParseOk(RunJson(R"({"name": "rls", "rls": {"inlet_pressure": "p_in", "mass_flow": "q"}})"));
  const auto& rls = std::get<RlsResidualConfig>(config.detectors.at(0).kind);
  const RlsResidualConfig defaults;
  EXPECT_EQ(rls.outlet_pressure_constant_pa, defaults.outlet_pressure_constant_pa);
  EXPECT_EQ(rls.forgetting_factor, 0.999);
  EXPECT_EQ(rls.initial_covariance, defaults.initial_covariance);
  EXPECT_EQ(rls.min_regressor, defaults.min_regressor);
  EXPECT_EQ(rls.max_covariance, defaults.max_covariance);
}

TEST(RunConfigJsonTest, ReadsEkfDetector) {
  const RunConfig config = ParseOk(RunJson(R"({
    "name": "ekf", "ekf": {"inlet_pressure": "p_in", "outlet_pressure": "p_out", "mass_flow": "q",
      "b": 2.5e9, "initial_d": 12, "initial_p2_std_pa": 2000, "initial_d_relative_std": 0.2,
      "inlet_pressure_noise_pa": 150, "mass_flow_noise_kg_s": 0.01, "outlet_pressure_noise_pa": 75,
      "p2_process_noise_pa": 5, "d_relative_random_walk": 1e-6, "substeps": 4,
      "residual": "EKF_RESIDUAL_KIND_PARAMETER_DEVIATION",
      "reference": {"kind": "REFERENCE_KIND_CALIBRATION_MEAN", "window": {"samples": "300"}}}})"));
  const auto& ekf = std::get<EkfResidualConfig>(config.detectors.at(0).kind);
  EXPECT_EQ(ekf.inlet_pressure, "p_in");
  EXPECT_EQ(ekf.outlet_pressure, "p_out");
  EXPECT_EQ(ekf.mass_flow, "q");
  EXPECT_EQ(ekf.b, 2.5e9);
  EXPECT_EQ(ekf.initial_d, 12.0);
  EXPECT_EQ(ekf.initial_p2_std_pa, 2000.0);
  EXPECT_EQ(ekf.initial_d_relative_std, 0.2);
  EXPECT_EQ(ekf.inlet_pressure_noise_pa, 150.0);
  EXPECT_EQ(ekf.mass_flow_noise_kg_s, 0.01);
  EXPECT_EQ(ekf.outlet_pressure_noise_pa, 75.0);
  EXPECT_EQ(ekf.p2_process_noise_pa, 5.0);
  EXPECT_EQ(ekf.d_relative_random_walk, 1e-6);
  EXPECT_EQ(ekf.substeps, 4);
  EXPECT_EQ(ekf.residual, EkfResidualKind::kParameterDeviation);
  EXPECT_EQ(ekf.reference.kind, ReferenceKind::kCalibrationMean);
  EXPECT_EQ(ekf.reference.reference_samples, 300);  // int64 written as a JSON string
  ExpectRoundTrip(config);
}

TEST(RunConfigJsonTest, EkfOmittedTuningTakesCoreDefaults) {
  const RunConfig config = ParseOk(RunJson(R"({"name": "ekf", "ekf": {"inlet_pressure": "p_in",
      "outlet_pressure": "p_out", "mass_flow": "q", "b": 1e9}})"));
  const auto& ekf = std::get<EkfResidualConfig>(config.detectors.at(0).kind);
  const EkfResidualConfig d;
  EXPECT_EQ(ekf.initial_p2_std_pa, d.initial_p2_std_pa);
  EXPECT_EQ(ekf.initial_d_relative_std, d.initial_d_relative_std);
  EXPECT_EQ(ekf.inlet_pressure_noise_pa, d.inlet_pressure_noise_pa);
  EXPECT_EQ(ekf.mass_flow_noise_kg_s, d.mass_flow_noise_kg_s);
  EXPECT_EQ(ekf.outlet_pressure_noise_pa, d.outlet_pressure_noise_pa);
  EXPECT_EQ(ekf.p2_process_noise_pa, d.p2_process_noise_pa);
  EXPECT_EQ(ekf.d_relative_random_walk, d.d_relative_random_walk);
  EXPECT_EQ(ekf.substeps, 1);
  EXPECT_EQ(ekf.residual, EkfResidualKind::kPredictionMinusMeasurement);
}

TEST(RunConfigJsonTest, ReadsRedlineWithAbsentLimitsAsNaN) {
  const RunConfig config = ParseOk(RunJson(
      R"({"name": "hi", "redline": {"channel": "p_out", "high": 3.5e6}},
         {"name": "both", "redline": {"channel": "t_in", "low": -0.0, "high": 0}})"));
  const auto& high_only = std::get<RedlineConfig>(config.detectors.at(0).kind);
  EXPECT_EQ(high_only.channel, "p_out");
  EXPECT_TRUE(std::isnan(high_only.low));
  EXPECT_EQ(high_only.high, 3.5e6);
  const auto& both = std::get<RedlineConfig>(config.detectors.at(1).kind);
  EXPECT_EQ(both.low, 0.0);  // a present zero is a limit, not "absent"
  EXPECT_TRUE(std::signbit(both.low));
  EXPECT_EQ(both.high, 0.0);
  ExpectRoundTrip(config);
}

TEST(RunConfigJsonTest, ReadsArmingCommandsInNanoseconds) {
  const RunConfig config = ParseOk(RunJson("", R"(, "arming": [
      {"t_s": 0.001}, {"t_s": 2.5, "detector": "rls", "armed": false}, {"t_s": -1e-9}])"));
  ASSERT_EQ(config.arming.size(), 3u);
  EXPECT_EQ(config.arming[0].t_ns, 1'000'000);
  EXPECT_EQ(config.arming[0].detector, "");
  EXPECT_TRUE(config.arming[0].armed);  // omitted: default true
  EXPECT_EQ(config.arming[1].t_ns, 2'500'000'000);
  EXPECT_EQ(config.arming[1].detector, "rls");
  EXPECT_FALSE(config.arming[1].armed);
  EXPECT_EQ(config.arming[2].t_ns, -1);
  ExpectRoundTrip(config);
}

TEST(RunConfigJsonTest, ProtoToCoreToProtoKeepsEveryField) {
  RunConfig config;
  config.run_id = "all";
  config.sample_rate_hz = 2000;
  config.ambient_pressure_pa = 90000;
  config.channels = {{"a", "kPa", true, ChannelRole::kInletPressure}};
  DetectorConfig d;
  d.name = "e";
  EkfResidualConfig ekf;
  ekf.inlet_pressure = "a";
  ekf.outlet_pressure = "b";
  ekf.mass_flow = "c";
  ekf.b = 3;
  ekf.residual = EkfResidualKind::kNormalizedInnovation;
  ekf.reference = {ReferenceKind::kCalibrationMean, 77, 5};
  d.kind = ekf;
  d.delta = {DeltaMethod::kMaxAbs, 9, 1.5, 0.5, 0.0, 2, 0.1, true, 30, 400};
  d.cusum = {4.0, true, 123456789};
  config.detectors = {d};
  config.arming = {{1'000'000'007, "e", false}};
  ExpectRoundTrip(config);
  absl::StatusOr<RunConfig> back = RunConfigFromProto(RunConfigToProto(config));
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->detectors[0].cusum.episode_merge_gap_ns, 123456789);
  EXPECT_EQ(back->arming[0].t_ns, 1'000'000'007);
  EXPECT_EQ(back->detectors[0].delta.calibration_samples, 400);
  EXPECT_EQ(std::get<EkfResidualConfig>(back->detectors[0].kind).reference.reference_skip_samples, 5);
}

// The settle after arming, the variance guard and the hysteresis (docs/tuning.md): read in
// seconds, converted at the run's rate, and kept through core -> proto -> JSON -> core.
TEST(RunConfigJsonTest, ReadsSettleGuardAndReleaseAndKeepsThem) {
  absl::StatusOr<RunConfig> config = ParseRunConfigJson(R"({
    "run_id": "r", "sample_rate_hz": 2000, "channels": [{"name": "x"}],
    "detectors": [{"name": "d", "signal": {"channel": "x"},
                   "cusum": {"variance_guard": {"seconds": 0.02}},
                   "hold": {"enabled": true, "release_fraction": 0.5},
                   "arming_settle": {"seconds": 3}, "trend": {"seconds": 5}}]})",
                                                       "test.json");
  ASSERT_TRUE(config.ok()) << config.status();
  const DetectorConfig& d = config->detectors[0];
  EXPECT_EQ(d.cusum.variance_guard_samples, 40);
  EXPECT_EQ(d.hold.release_fraction, 0.5);
  EXPECT_EQ(d.arming_settle_samples, 6000);
  EXPECT_EQ(d.trend_samples, 10000);
  ExpectRoundTrip(*config);
  absl::StatusOr<RunConfig> written = ParseRunConfigJson(RunConfigToJson(*config), "written.json");
  ASSERT_TRUE(written.ok()) << written.status();
  EXPECT_EQ(written->detectors[0].trend_samples, 10000);  // what tune writes out is read back
  // Left out, they are off: Eq. (7) as written, monitoring from the first armed sample.
  absl::StatusOr<RunConfig> plain = ParseRunConfigJson(
      R"({"run_id": "r", "channels": [{"name": "x"}], "detectors": [{"name": "d", "signal": {"channel": "x"}}]})",
      "test.json");
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_EQ(plain->detectors[0].cusum.variance_guard_samples, 0);
  EXPECT_EQ(plain->detectors[0].hold.release_fraction, 1.0);
  EXPECT_EQ(plain->detectors[0].arming_settle_samples, 0);
  EXPECT_EQ(plain->detectors[0].trend_samples, 0);
  ExpectInvalid(R"({"run_id": "r", "channels": [{"name": "x"}],
    "detectors": [{"name": "d", "signal": {"channel": "x"}, "arming_settle": {"seconds": -1}}]})",
                "test.json: detectors[0].arming_settle: seconds must be finite and >= 0, got -1");
}

// Seconds -> samples: round(seconds * rate), at several rates.
struct SecondsCase {
  double rate_hz;
  double seconds;
  int64_t samples;
};

class SecondsToSamplesTest : public ::testing::TestWithParam<SecondsCase> {};

TEST_P(SecondsToSamplesTest, RoundsToNearestSample) {
  const SecondsCase c = GetParam();
  hotfire::v1::RunConfig proto;
  proto.set_sample_rate_hz(c.rate_hz);
  hotfire::v1::Detector* d = proto.add_detectors();
  d->set_name("d");
  d->mutable_passthrough()->set_channel("x");
  d->mutable_delta()->mutable_theta()->set_seconds(c.seconds);
  absl::StatusOr<RunConfig> config = RunConfigFromProto(proto);
  ASSERT_TRUE(config.ok()) << config.status();
  EXPECT_EQ(config->detectors[0].delta.theta_samples, c.samples);
}

INSTANTIATE_TEST_SUITE_P(Rates, SecondsToSamplesTest,
                         ::testing::Values(SecondsCase{1000, 0.5, 500}, SecondsCase{1000, 0.002, 2},
                                           SecondsCase{1000, 0.0024, 2}, SecondsCase{1000, 0.0026, 3},
                                           SecondsCase{1, 600, 600}, SecondsCase{1, 2.4, 2},
                                           SecondsCase{44100, 0.01, 441},
                                           SecondsCase{3, 1.5, 5}));  // 4.5 rounds away from zero

TEST(RunConfigJsonTest, SecondsGivingFewerSamplesThanTheMinimumNameTheField) {
  ExpectInvalid(RunJson(R"({"name": "a", "passthrough": {"channel": "vib"}},
                          {"name": "b", "passthrough": {"channel": "vib"},
                           "delta": {"theta": {"seconds": 0.001}}})"),
                "test.json: detectors[1].delta.theta: 0.001 s at 1000 Hz is 1 sample, must be >= 2");
  ExpectInvalid(RunJson(R"({"name": "a", "signal": {"channel": "vib",
                           "reference": {"window": {"seconds": 0.0004}}}})"),
                "test.json: detectors[0].signal.reference.window: 0.0004 s at 1000 Hz is 0 samples, "
                "must be >= 1");
}

TEST(RunConfigJsonTest, NegativeSecondsNameTheField) {
  ExpectInvalid(RunJson(R"({"name": "a", "passthrough": {"channel": "vib"},
                           "delta": {"guard": {"seconds": -0.5}}})"),
                "test.json: detectors[0].delta.guard: seconds must be finite and >= 0, got -0.5");
}

TEST(RunConfigJsonTest, SecondsNeedAPositiveSampleRate) {
  ExpectInvalid(R"({"sample_rate_hz": 0, "detectors": [{"name": "a", "passthrough": {"channel": "x"},
                   "delta": {"holdoff": {"seconds": 1}}}]})",
                "test.json: detectors[0].delta.holdoff: 1 s cannot be converted to samples: "
                "sample_rate_hz must be > 0, got 0");
}

TEST(RunConfigJsonTest, SamplesAreLeftForTheCoreToRangeCheck) {
  // theta = 1 sample is out of range, but that is RunMonitor::Create's error to report.
  const RunConfig config = ParseOk(RunJson(R"({"name": "a", "passthrough": {"channel": "vib"},
                                              "delta": {"theta": {"samples": 1}}})"));
  EXPECT_EQ(config.detectors[0].delta.theta_samples, 1);
}

TEST(RunConfigJsonTest, EmptyWindowNamesTheField) {
  ExpectInvalid(RunJson(R"({"name": "a", "passthrough": {"channel": "vib"},
                           "delta": {"calibration": {}}})"),
                "test.json: detectors[0].delta.calibration: set either samples or seconds");
}

TEST(RunConfigJsonTest, MissingDetectorKindNamesTheDetector) {
  ExpectInvalid(RunJson(R"({"name": "a", "passthrough": {"channel": "vib"}}, {"name": "b"})"),
                "test.json: detectors[1]: set one of signal, passthrough, rls, ekf, redline, multivariate, group");
}

// Every required name, by the path it is reported under.
struct RequiredCase {
  std::string detector_json;
  std::string path;
};

class RequiredFieldTest : public ::testing::TestWithParam<RequiredCase> {};

TEST_P(RequiredFieldTest, MissingRequiredNameIsReportedWithItsPath) {
  ExpectInvalid(RunJson(GetParam().detector_json),
                "test.json: " + GetParam().path + ": is required");
}

INSTANTIATE_TEST_SUITE_P(
    Fields, RequiredFieldTest,
    ::testing::Values(
        RequiredCase{R"({"passthrough": {"channel": "vib"}})", "detectors[0].name"},
        RequiredCase{R"({"name": "s", "signal": {}})", "detectors[0].signal.channel"},
        RequiredCase{R"({"name": "p", "passthrough": {}})", "detectors[0].passthrough.channel"},
        RequiredCase{R"({"name": "r", "rls": {"mass_flow": "q"}})", "detectors[0].rls.inlet_pressure"},
        RequiredCase{R"({"name": "r", "rls": {"inlet_pressure": "p_in"}})", "detectors[0].rls.mass_flow"},
        RequiredCase{R"({"name": "e", "ekf": {"outlet_pressure": "p_out", "mass_flow": "q"}})",
                     "detectors[0].ekf.inlet_pressure"},
        RequiredCase{R"({"name": "e", "ekf": {"inlet_pressure": "p_in", "mass_flow": "q"}})",
                     "detectors[0].ekf.outlet_pressure"},
        RequiredCase{R"({"name": "e", "ekf": {"inlet_pressure": "p_in", "outlet_pressure": "p_out"}})",
                     "detectors[0].ekf.mass_flow"},
        RequiredCase{R"({"name": "l", "redline": {"high": 1}})", "detectors[0].redline.channel"}));

TEST(RunConfigJsonTest, MissingChannelNameIsReportedWithItsPath) {
  ExpectInvalid(R"({"channels": [{"name": "a"}, {"unit": "Pa"}]})",
                "test.json: channels[1].name: is required");
}

TEST(RunConfigJsonTest, NonFiniteTimeIsReportedWithItsPath) {
  ExpectInvalid(RunJson("", R"(, "arming": [{"t_s": 1}, {"t_s": "Infinity"}])"),
                "test.json: arming[1].t_s: must be finite with |t| < 9.2e9 s, got inf");
  ExpectInvalid(RunJson(R"({"name": "a", "passthrough": {"channel": "vib"},
                           "cusum": {"episode_merge_gap_s": 1e12}})"),
                "test.json: detectors[0].cusum.episode_merge_gap_s: must be finite with "
                "|t| < 9.2e9 s, got 1e+12");
}

TEST(RunConfigJsonTest, UnknownEnumValueFromABinaryMessageIsReported) {
  hotfire::v1::RunConfig proto;
  hotfire::v1::Detector* d = proto.add_detectors();
  d->set_name("d");
  d->mutable_passthrough()->set_channel("x");
  d->mutable_delta()->set_method(static_cast<hotfire::v1::DeltaMethod>(42));
  absl::StatusOr<RunConfig> config = RunConfigFromProto(proto);
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(config.status().message()), "detectors[0].delta.method: unknown value 42");
}

TEST(RunConfigJsonTest, UnknownJsonFieldIsNamedWithTheSource) {
  absl::StatusOr<RunConfig> config =
      ParseRunConfigJson(RunJson(R"({"name": "a", "passthrough": {"channel": "vib"},
                                    "delta": {"thetta": {"samples": 3}}})"),
                         "configs/bad.json");
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(config.status().message()), HasSubstr("configs/bad.json: invalid JSON: "));
  EXPECT_THAT(std::string(config.status().message()), HasSubstr("thetta: Cannot find field"));
}

TEST(RunConfigJsonTest, WrongJsonTypeIsReportedWithTheSource) {
  absl::StatusOr<RunConfig> config =
      ParseRunConfigJson(R"({"sample_rate_hz": "fast"})", "rate.json");
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(config.status().message()), HasSubstr("rate.json: invalid JSON: "));
  EXPECT_THAT(std::string(config.status().message()), HasSubstr("fast"));
}

TEST(RunConfigJsonTest, MalformedJsonIsReportedWithTheSource) {
  absl::StatusOr<RunConfig> config = ParseRunConfigJson(R"({"run_id": )", "cut.json");
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(config.status().message()), HasSubstr("cut.json: invalid JSON: "));
}

TEST(RunConfigJsonTest, MissingFileIsNotFoundNamingThePath) {
  absl::StatusOr<RunConfig> config = ReadRunConfigJson("/nonexistent/dir/run.json");
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(config.status().message()), HasSubstr("/nonexistent/dir/run.json"));
}

TEST(RunConfigJsonTest, ReferenceRunExampleLoads) {
  absl::StatusOr<RunConfig> config =
      ReadRunConfigJson(std::string(HOTFIRE_SOURCE_DIR) + "/configs/reference_run.json");
  ASSERT_TRUE(config.ok()) << config.status();
  EXPECT_EQ(config->run_id, "reference_run");
  ASSERT_EQ(config->channels.size(), 5u);
  EXPECT_EQ(config->channels[3].name, "t_in");
  EXPECT_EQ(config->channels[4].role, ChannelRole::kTemperature);
  ASSERT_EQ(config->detectors.size(), 4u);

  const DetectorConfig& rls = config->detectors[0];
  ASSERT_TRUE(std::holds_alternative<RlsResidualConfig>(rls.kind));
  EXPECT_EQ(rls.delta.method, DeltaMethod::kStandardDeviation);
  EXPECT_EQ(rls.delta.t_det, 3.0);
  EXPECT_EQ(rls.delta.alpha, 0.97);
  EXPECT_EQ(rls.delta.theta_samples, 500);
  EXPECT_EQ(rls.cusum.lambda, 2.0);

  const DetectorConfig& ekf = config->detectors[1];
  ASSERT_TRUE(std::holds_alternative<EkfResidualConfig>(ekf.kind));
  EXPECT_EQ(ekf.delta.method, DeltaMethod::kStandardDeviation);
  EXPECT_EQ(ekf.delta.t_det, 3.0);
  EXPECT_EQ(ekf.cusum.lambda, 2.0);

  ASSERT_TRUE(std::holds_alternative<RedlineConfig>(config->detectors[2].kind));
  EXPECT_EQ(std::get<RedlineConfig>(config->detectors[2].kind).channel, "p_out");

  const DetectorConfig& signal = config->detectors[3];
  ASSERT_TRUE(std::holds_alternative<SignalResidualConfig>(signal.kind));
  EXPECT_EQ(std::get<SignalResidualConfig>(signal.kind).channel, "p_out");
  EXPECT_EQ(std::get<SignalResidualConfig>(signal.kind).reference.reference_samples, 1000);
  EXPECT_EQ(signal.delta.method, DeltaMethod::kFixed);
  EXPECT_GT(signal.delta.fixed_delta, 0.0);
  EXPECT_EQ(signal.cusum.episode_merge_gap_ns, 500'000'000);

  ASSERT_EQ(config->arming.size(), 3u);
  EXPECT_EQ(config->arming[1].t_ns, 5'500'000'000);  // armed after the start-up transient
  ExpectRoundTrip(*config);
}

// Files written before v1's rename of Cusum.lambda read as they did: the old key, the new one and
// its lowerCamelCase JSON name give the same message, and it is written back with the new name.
TEST(RunConfigJsonTest, TheOldLambdaKeyParsesToTheSameConfigurationAsThresholdFactor) {
  const std::string detector = R"({"name": "sig", "signal": {"channel": "vib"}, "cusum": {"KEY": 7, "sum_cap": 2}})";
  auto with_key = [&](const std::string& key) {
    std::string d = detector;
    d.replace(d.find("KEY"), 3, key);
    return RunJson(d);
  };
  const RunConfig current = ParseOk(with_key("threshold_factor"));
  ASSERT_EQ(current.detectors.size(), 1u);
  EXPECT_EQ(current.detectors[0].cusum.lambda, 7.0);  // not the default 2
  for (const std::string key : {"lambda", "thresholdFactor"}) {
    const RunConfig other = ParseOk(with_key(key));
    std::string diff;
    google::protobuf::util::MessageDifferencer differencer;
    differencer.ReportDifferencesToString(&diff);
    EXPECT_TRUE(differencer.Compare(RunConfigToProto(current), RunConfigToProto(other))) << key << ": " << diff;
  }
  const std::string written = RunConfigToJson(current);
  EXPECT_THAT(written, HasSubstr("\"threshold_factor\": 7"));
  EXPECT_THAT(written, ::testing::Not(HasSubstr("\"lambda\"")));
}

// Every example configuration of the repository, rewritten with the old key, is the same
// configuration (the examples use the new one).
TEST(RunConfigJsonTest, TheReferenceRunWithTheOldKeyIsTheSameConfiguration) {
  absl::StatusOr<std::string> text = ReadTextFile(std::string(HOTFIRE_SOURCE_DIR) + "/configs/reference_run.json");
  ASSERT_TRUE(text.ok()) << text.status();
  std::string old_style = *text;
  int replaced = 0;
  for (size_t at = old_style.find("\"threshold_factor\""); at != std::string::npos;
       at = old_style.find("\"threshold_factor\"", at)) {
    old_style.replace(at, std::string("\"threshold_factor\"").size(), "\"lambda\"");
    ++replaced;
  }
  ASSERT_GT(replaced, 0) << "configs/reference_run.json sets no threshold_factor";
  const RunConfig current = ParseOk(*text);
  const RunConfig old = ParseOk(old_style);
  EXPECT_EQ(RunConfigToJson(old), RunConfigToJson(current));
}

TEST(RunConfigJsonTest, ANonPositiveThresholdFactorIsRefusedByItsName) {
  ExpectInvalid(RunJson(R"({"name": "sig", "signal": {"channel": "vib"}, "cusum": {"threshold_factor": 0}})"),
                "test.json: detectors[0].cusum.threshold_factor: must be > 0 and finite, got 0");
  ExpectInvalid(RunJson(R"({"name": "sig", "signal": {"channel": "vib"}, "cusum": {"lambda": -1}})"),
                "test.json: detectors[0].cusum.threshold_factor: must be > 0 and finite, got -1");
}

}  // namespace
}  // namespace hotfire::formats
