// Properties of liquid water as functions of temperature, at about atmospheric pressure, for the
// water-cooling circuit simulator.
//
// Units: temperature in K; density kg/m^3; dynamic viscosity Pa s (= kg/(m s)); speed of sound
// m/s; specific heat J/(kg K). Correlations (t = T - 273.15 in degrees Celsius):
//   - density: Kell (1975), J. Chem. Eng. Data 20(1), the 1-atm rational fit, 0-150 C, within
//     0.01 kg/m^3 of IAPWS-95 over 0-100 C;
//   - viscosity: Vogel's equation mu = A exp(B / (T - C)) with A = 0.02939 mPa s, B = 507.88 K,
//     C = 149.3 K (the fit quoted for 0-100 C, within ~1% of IAPWS 2008);
//   - speed of sound: Marczak (1997), J. Acoust. Soc. Am. 102(5), 5th-order polynomial, 0-95 C,
//     within 0.02 m/s of Del Grosso and Mader.
// The pressure dependence (60 bar changes density by 0.3%, sound speed by ~1%) is left out: it is
// the same at every operating point of the run and does not drift.
//
// Outside 273.15-373.15 K the formulas are still evaluated but are not meaningful; the simulator
// stays within 285-330 K. Pure functions, thread-safe.
#ifndef HOTFIRE_SIM_FLUID_PROPERTIES_H_
#define HOTFIRE_SIM_FLUID_PROPERTIES_H_

namespace hotfire::sim {

// Isobaric specific heat, taken constant: it varies by < 0.2% over 285-330 K (4186 -> 4180).
inline constexpr double kWaterSpecificHeatJPerKgK = 4182.0;

double WaterDensity(double temperature_k);       // kg/m^3, Kell (1975)
double WaterViscosity(double temperature_k);     // Pa s, Vogel
double WaterSoundSpeed(double temperature_k);    // m/s, Marczak (1997)

}  // namespace hotfire::sim

#endif  // HOTFIRE_SIM_FLUID_PROPERTIES_H_
