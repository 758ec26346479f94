#include "hotfire/sim/fluid_properties.h"

#include <cmath>

namespace hotfire::sim {
namespace {
constexpr double kCelsiusOffsetK = 273.15;
}  // namespace

double WaterDensity(double temperature_k) {
  const double t = temperature_k - kCelsiusOffsetK;
  // Horner form of Kell's numerator a0 + a1 t + ... + a5 t^5, over 1 + b t.
  const double numerator =
      999.83952 +
      t * (16.945176 + t * (-7.9870401e-3 + t * (-46.170461e-6 + t * (105.56302e-9 + t * -280.54253e-12))));
  return numerator / (1.0 + 16.879850e-3 * t);
}

double WaterViscosity(double temperature_k) {
  constexpr double kA = 0.02939e-3;  // Pa s
  constexpr double kB = 507.88;      // K
  constexpr double kC = 149.3;       // K
  return kA * std::exp(kB / (temperature_k - kC));
}

double WaterSoundSpeed(double temperature_k) {
  const double t = temperature_k - kCelsiusOffsetK;
  return 1402.385 +
         t * (5.038813 + t * (-5.799136e-2 + t * (3.287156e-4 + t * (-1.398845e-6 + t * 2.787860e-9))));
}

}  // namespace hotfire::sim
