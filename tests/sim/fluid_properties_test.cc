#include "hotfire/sim/fluid_properties.h"

#include <ostream>

#include "gtest/gtest.h"

namespace hotfire::sim {
namespace {

// Reference values for liquid water at 0.101325 MPa from IAPWS-95 / IAPWS 2008 viscosity as
// tabulated by NIST (webbook.nist.gov, "Thermophysical properties of fluid systems").
struct WaterPoint {
  double t_k;
  double density_kg_m3;
  double viscosity_pa_s;
  double sound_speed_m_s;
};

void PrintTo(const WaterPoint& p, std::ostream* os) { *os << p.t_k << " K"; }

class WaterPropertiesTest : public ::testing::TestWithParam<WaterPoint> {};

TEST_P(WaterPropertiesTest, DensityMatchesIapwsWithinTenthOfKgPerCubicMetre) {
  EXPECT_NEAR(WaterDensity(GetParam().t_k), GetParam().density_kg_m3, 0.1);
}

TEST_P(WaterPropertiesTest, ViscosityMatchesIapwsWithinOnePercent) {
  EXPECT_NEAR(WaterViscosity(GetParam().t_k), GetParam().viscosity_pa_s,
              0.01 * GetParam().viscosity_pa_s);
}

TEST_P(WaterPropertiesTest, SoundSpeedMatchesIapwsWithinHalfMetrePerSecond) {
  EXPECT_NEAR(WaterSoundSpeed(GetParam().t_k), GetParam().sound_speed_m_s, 0.5);
}

INSTANTIATE_TEST_SUITE_P(
    Nist, WaterPropertiesTest,
    ::testing::Values(WaterPoint{283.15, 999.70, 1.3059e-3, 1447.3},
                      WaterPoint{293.15, 998.21, 1.0016e-3, 1482.3},
                      WaterPoint{303.15, 995.65, 0.7972e-3, 1509.2},
                      WaterPoint{323.15, 988.03, 0.5465e-3, 1542.6}));

TEST(WaterPropertiesTest, DensityPeaksNearFourDegreesCelsius) {
  const double at4 = WaterDensity(277.13);
  EXPECT_GT(at4, WaterDensity(275.15));
  EXPECT_GT(at4, WaterDensity(279.15));
  EXPECT_NEAR(at4, 999.97, 0.01);
}

TEST(WaterPropertiesTest, ViscosityFallsAndSoundSpeedRisesAsWaterWarms) {
  for (double t = 285.0; t < 330.0; t += 1.0) {
    EXPECT_LT(WaterViscosity(t + 1.0), WaterViscosity(t)) << t;
    EXPECT_GT(WaterSoundSpeed(t + 1.0), WaterSoundSpeed(t)) << t;
  }
}

}  // namespace
}  // namespace hotfire::sim
