// The covariance update of OutletPressureEkf (ekf.h): the Joseph form computed as its upper
// triangle keeps P exactly symmetric and positive definite over long runs, also with the
// extreme gains of a near-noiseless sensor or a vague prior.
#include <bit>
#include <cmath>
#include <cstdint>
#include <tuple>

#include <Eigen/Core>

#include "gtest/gtest.h"
#include "hotfire/circuit_model.h"
#include "hotfire/ekf.h"

namespace hotfire {
namespace {

uint64_t Bits(double x) { return std::bit_cast<uint64_t>(x); }

constexpr double kB = 1480.0 * 1480.0 / 1e-3;
constexpr double kD = kB * 2.9914175e-3;

// (outlet_pressure_noise_pa, initial_p2_std_pa, seed): a gain near 1 (sensor far better than the
// prior) and near 0 (sensor far worse).
class EkfCovarianceTest : public ::testing::TestWithParam<std::tuple<double, double, uint64_t>> {};

TEST_P(EkfCovarianceTest, StaysExactlySymmetricAndPositiveDefinite) {
  const auto [sensor_noise, prior_std, seed] = GetParam();
  EkfResidualConfig config;
  config.b = kB;
  config.initial_d = kD;
  config.outlet_pressure_noise_pa = sensor_noise;
  config.initial_p2_std_pa = prior_std;
  OutletPressureEkf ekf = *OutletPressureEkf::Create(config);
  uint64_t state = seed;
  auto noise = [&state] {  // uniform in [-0.5, 0.5)
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5;
  };
  for (int i = 0; i < 100000; ++i) {
    const double p1 = 60e5 + 1e3 * noise();
    const double q = 3.0 + 0.02 * noise();
    const double p2 = SteadyStateOutletPressure(kD, 60e5, 3.0, kB) + 4.0 * sensor_noise * noise();
    const EkfStep step = ekf.Step(p1, q, p2, 1e-3);
    ASSERT_EQ(step.fault, InputFault::kNone);
    const Eigen::Matrix2d& p = ekf.covariance();
    ASSERT_EQ(Bits(p(0, 1)), Bits(p(1, 0))) << i;
    ASSERT_GT(p(0, 0), 0.0) << i;
    ASSERT_GT(p(1, 1), 0.0) << i;
    // Positive definite: the determinant, relative to the diagonal product, stays positive.
    ASSERT_GT(p(0, 0) * p(1, 1) - p(0, 1) * p(1, 0), 0.0) << i;
    ASSERT_EQ(step.p2_variance, p(0, 0));
    ASSERT_EQ(step.d_variance, p(1, 1));
    if (i > 0) {  // the first sample initialises the filter: no prediction, no NIS
      ASSERT_TRUE(step.initialized);
      ASSERT_EQ(step.nis, step.innovation * step.innovation * (1.0 / step.innovation_variance));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Gains, EkfCovarianceTest,
                         ::testing::Combine(::testing::Values(1e-2, 50.0, 1e5), ::testing::Values(1.0, 1e4, 1e7),
                                            ::testing::Values<uint64_t>(3)));

}  // namespace
}  // namespace hotfire
