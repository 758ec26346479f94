#include "hotfire/units.h"

#include <gtest/gtest.h>

namespace hotfire {
namespace {

TEST(UnitsTest, ConvertsPressuresToPascal) {
  EXPECT_DOUBLE_EQ(ParseUnit("bar")->ToSi(60.0), 6.0e6);
  EXPECT_DOUBLE_EQ(ParseUnit("kPa")->ToSi(1.5), 1500.0);
  EXPECT_DOUBLE_EQ(ParseUnit("MPa")->ToSi(2.0), 2.0e6);
  EXPECT_NEAR(ParseUnit("psi")->ToSi(14.503773773), 1.0e5, 1e-4);  // 1 bar = 14.503773773 psi
  EXPECT_EQ(ParseUnit("Pa")->quantity, Quantity::kPressure);
}

TEST(UnitsTest, ConvertsFlowsAndTemperatures) {
  EXPECT_DOUBLE_EQ(ParseUnit("g/s")->ToSi(3500.0), 3.5);
  EXPECT_EQ(ParseUnit("l/min")->quantity, Quantity::kVolumeFlow);
  EXPECT_DOUBLE_EQ(ParseUnit("l/min")->ToSi(60.0), 1e-3);
  EXPECT_DOUBLE_EQ(ParseUnit("degC")->ToSi(20.0), 293.15);
  EXPECT_DOUBLE_EQ(ParseUnit("degC")->FromSi(293.15), 20.0);
}

TEST(UnitsTest, EmptyUnitMeansNoConversion) {
  const auto unit = ParseUnit("");
  ASSERT_TRUE(unit.ok());
  EXPECT_EQ(unit->quantity, Quantity::kOther);
  EXPECT_EQ(unit->ToSi(1.25), 1.25);
}

TEST(UnitsTest, UnknownUnitIsInvalidArgumentListingTheAcceptedOnes) {
  const auto unit = ParseUnit("bars");
  ASSERT_EQ(unit.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(unit.status().message().find("unknown unit 'bars'"), absl::string_view::npos);
  EXPECT_NE(unit.status().message().find("kPa"), absl::string_view::npos);
}

}  // namespace
}  // namespace hotfire
