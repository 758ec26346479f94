#include "hotfire/formats/outputs_proto.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "gtest/gtest.h"

namespace hotfire::formats {
namespace {

DetectorOutput Output(double residual, bool s1, bool s2, DetectorState state, InputFault fault) {
  DetectorOutput o;
  o.residual = residual;
  o.delta = residual * 2;
  o.s1 = 1.5;
  o.s2 = -0.0;
  o.flag_s1 = s1;
  o.flag_s2 = s2;
  o.delta_at_floor = s1 && s2;
  o.state = state;
  o.input_fault = fault;
  o.estimate = 101325.0;
  o.nis = std::numeric_limits<double>::infinity();
  o.covariance = 1e-300;
  return o;
}

bool SameBits(double a, double b) { return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b); }

TEST(OutputsProtoTest, RoundTripKeepsEveryFieldBitForBit) {
  // Two samples x three detectors, row-major.
  const double payload_nan = std::bit_cast<double>(uint64_t{0x7ff8000000000123});
  const std::vector<DetectorOutput> rows = {
      Output(0.25, true, false, DetectorState::kMonitoring, InputFault::kNone),
      Output(payload_nan, false, false, DetectorState::kInputInvalid, InputFault::kNotFinite),
      Output(-3.0, true, true, DetectorState::kDisarmed, InputFault::kNone),
      Output(1e-17, false, true, DetectorState::kWarmingUp, InputFault::kNone),
      Output(-0.0, false, false, DetectorState::kCalibrating, InputFault::kNegativePressureDrop),
      Output(7.0, false, false, DetectorState::kInputInvalid, InputFault::kTimeNotIncreasing),
  };
  const std::vector<int64_t> t = {1'000'000, 2'000'000};
  v1::Outputs proto;
  AppendOutputs(42, t, rows, 3, &proto);
  EXPECT_EQ(proto.first_sequence(), 42);
  ASSERT_EQ(proto.detectors_size(), 3);
  EXPECT_EQ(proto.detectors(2).flags(0), 1u | 2u | 4u);  // S1, S2, floor
  EXPECT_EQ(proto.detectors(1).state(1), v1::DETECTOR_STATE_CALIBRATING);

  auto back = OutputsFromProto(proto, 3);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const DetectorOutput& a = rows[i];
    const DetectorOutput& b = (*back)[i];
    EXPECT_TRUE(SameBits(a.residual, b.residual)) << i;
    EXPECT_TRUE(SameBits(a.delta, b.delta)) << i;
    EXPECT_TRUE(SameBits(a.s1, b.s1)) << i;
    EXPECT_TRUE(SameBits(a.s2, b.s2)) << i;
    EXPECT_EQ(a.flag_s1, b.flag_s1) << i;
    EXPECT_EQ(a.flag_s2, b.flag_s2) << i;
    EXPECT_EQ(a.delta_at_floor, b.delta_at_floor) << i;
    EXPECT_EQ(a.state, b.state) << i;
    EXPECT_EQ(a.input_fault, b.input_fault) << i;
    EXPECT_TRUE(SameBits(a.estimate, b.estimate)) << i;
    EXPECT_TRUE(SameBits(a.nis, b.nis)) << i;
    EXPECT_TRUE(SameBits(a.covariance, b.covariance)) << i;
  }
}

TEST(OutputsProtoTest, AppendingTwiceEqualsAppendingOnce) {
  std::vector<DetectorOutput> rows;
  for (int i = 0; i < 10; ++i) rows.push_back(Output(i, i % 3 == 0, false, DetectorState::kMonitoring, InputFault::kNone));
  std::vector<int64_t> t(5);
  for (int i = 0; i < 5; ++i) t[i] = 10 * i;
  v1::Outputs once, twice;
  AppendOutputs(7, t, rows, 2, &once);
  AppendOutputs(7, std::span(t).first(2), std::span(rows).first(4), 2, &twice);
  AppendOutputs(9, std::span(t).subspan(2), std::span(rows).subspan(4), 2, &twice);
  EXPECT_EQ(once.SerializeAsString(), twice.SerializeAsString());
}

TEST(OutputsProtoTest, RejectsAMissingDetectorSeries) {
  v1::Outputs proto;
  proto.add_t_ns(1);
  proto.add_detectors();
  auto rows = OutputsFromProto(proto, 2);
  EXPECT_EQ(rows.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(rows.status().message().find("1 detector series, expected 2"), std::string::npos) << rows.status();
}

TEST(OutputsProtoTest, RejectsARaggedSeriesNamingTheField) {
  std::vector<DetectorOutput> rows = {Output(1, false, false, DetectorState::kMonitoring, InputFault::kNone),
                                      Output(2, false, false, DetectorState::kMonitoring, InputFault::kNone)};
  std::vector<int64_t> t = {1, 2};
  v1::Outputs proto;
  AppendOutputs(0, t, rows, 1, &proto);
  proto.mutable_detectors(0)->mutable_nis()->RemoveLast();
  auto back = OutputsFromProto(proto, 1);
  EXPECT_EQ(back.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(back.status().message().find("outputs.detectors[0].nis: 1 values for 2 samples"), std::string::npos)
      << back.status();
}

TEST(OutputsProtoTest, RejectsAnUnknownStateValue) {
  std::vector<DetectorOutput> rows = {Output(1, false, false, DetectorState::kMonitoring, InputFault::kNone)};
  std::vector<int64_t> t = {1};
  v1::Outputs proto;
  AppendOutputs(0, t, rows, 1, &proto);
  proto.mutable_detectors(0)->set_state(0, static_cast<v1::DetectorStateProto>(99));
  auto back = OutputsFromProto(proto, 1);
  EXPECT_EQ(back.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(back.status().message().find("state[0]: unknown state 99"), std::string::npos) << back.status();
}

}  // namespace
}  // namespace hotfire::formats
