// CUSUM run-length theory: how often Eq. (7) raises a false alarm on fault-free residuals, and
// the inverse, the lambda that meets a target rate of false alarms per hour of armed time.
//
// The model. Hotfire's CUSUM (cusum.h) is S1(t) = max(0, S1(t-1) + r(t) - delta), flagged when
// S1 > lambda * delta, and S2 the same on -r. With the adaptive delta = t_det * sigma (Eq. 8-9,
// sigma the residual's standard deviation, learned by the window) and z = r / sigma, S1 / sigma is
// the one-sided CUSUM of z with reference value k = t_det and decision interval h = lambda * t_det:
//   S(t) = max(0, S(t-1) + z(t) - k),   alarm when S(t) > h.
// For z iid N(0, 1) its average run length ARL (the expected number of samples from S = 0 to the
// first alarm) is what this header computes. The two-sided CUSUM alarms when either side does.
//
// What the model leaves out, and how it is handled:
// - Autocorrelated residuals: for large h the CUSUM of a stationary series behaves like one of
//   white noise with the LONG-RUN standard deviation sigma_LR (its partial sums do), while delta
//   is still t_det times the MARGINAL sigma. So k and h are divided by sqrt(v), v = sigma_LR^2 /
//   sigma^2 (LongRunVarianceRatio), which is what `variance_ratio` does below.
// - delta is estimated over a finite window theta and filtered: its sampling noise (relative std
//   about 1/sqrt(2 theta * (1 - alpha)/(1 + alpha))) is ignored; the tune library checks the
//   prediction against the empirical rate on data for that reason.
// - Non-Gaussian tails are not modelled; again the empirical check is the guard.
//
// Units: k, h and the ARLs are in samples (ARL) and in units of the residual's standard deviation
// (k, h); sample rates in Hz; rates in false alarms per hour.
//
// Pure functions: thread-safe, no state, no allocation except MarkovChainArl's matrix (m^2
// doubles) and LongRunVarianceRatio's autocovariances.
#ifndef HOTFIRE_RUN_LENGTH_H_
#define HOTFIRE_RUN_LENGTH_H_

#include <cstdint>
#include <span>

#include "absl/status/statusor.h"

namespace hotfire {

// Siegmund's approximation (D. Siegmund 1985, "Sequential Analysis", Springer; as quoted in
// Montgomery's "Introduction to Statistical Quality Control", chapter on the CUSUM) of the one-sided ARL of
// S(t) = max(0, S(t-1) + z(t) - k), alarm when S > h, z iid N(mu, 1):
//   ARL = (exp(-2 Delta b) + 2 Delta b - 1) / (2 Delta^2),  Delta = mu - k,  b = h + 1.166,
// and b^2 when Delta = 0. Here mu = 0 (in control): Delta = -k. k >= 0, h >= 0 and both finite;
// NaN otherwise. Overflows to +inf for very large k * h (an ARL beyond 1e308 samples).
double SiegmundArl(double k, double h);

// The same ARL by the Markov-chain approximation of Brook & Evans (1972, Biometrika 59, 539-549).
// Discretisation: w = 2h / (2m - 1); transient state i = 0..m-1 stands for S in
// ((i - 1/2) w, (i + 1/2) w] (state 0 also holds the atom S = 0), represented by S = i w; S > h =
// (m - 1/2) w absorbs. R(i, j) = Phi((j + 1/2) w - i w + k) - Phi((j - 1/2) w - i w + k) for j >= 1,
// R(i, 0) = Phi(w/2 - i w + k); the ARLs from each state solve (I - R) L = 1 (Eigen's partial-
// pivoting LU), and the ARL from S = 0 is L(0). `states` m in [2, kMaxMarkovStates]; h = 0 gives
// the exact 1 / (1 - Phi(k)). Loses accuracy once 1 - (largest eigenvalue of R) nears the double
// epsilon, i.e. ARL beyond ~1e13: use SiegmundArl there (CusumArl does). NaN for invalid input.
inline constexpr int kDefaultMarkovStates = 200;
inline constexpr int kMaxMarkovStates = 2000;
double MarkovChainArl(double k, double h, int states = kDefaultMarkovStates);

// The one-sided ARL Hotfire uses for predictions: MarkovChainArl with kDefaultMarkovStates and
// half that, combined by Richardson's extrapolation (the chain's error falls as 1/m^2), or
// SiegmundArl when the chain's answer exceeds kMarkovArlLimit (where the chain loses precision
// and either answer means "practically never").
inline constexpr double kMarkovArlLimit = 1e12;
double CusumArl(double k, double h);

// Two-sided ARL from the one-sided ones of the upper (S1) and lower (S2) CUSUM:
//   1 / ARL2 = 1 / ARL_upper + 1 / ARL_lower
// (Montgomery, ibid.). It treats the two alarm times as if the
// sums were independent renewal processes; S1 and S2 are not independent (one is 0 while the
// other grows), so it is exact only asymptotically, for large ARL, where alarms are rare events.
// Symmetric case: ARL2 = ARL1 / 2.
double TwoSidedArl(double arl_upper, double arl_lower);

// 3600 * f_s / ARL2: false alarms per hour of armed time, one alarm per run length (after an
// alarm the sums are taken to start afresh, as Page's CUSUM does; Hotfire's sums do not restart by
// default, but the flagged samples of one excursion form one alarm episode).
double FalseAlarmsPerHour(double arl_two_sided, double sample_rate_hz);

// The long-run variance ratio v = sigma_LR^2 / sigma^2 = 1 + 2 sum_{j>=1} rho_j of a stationary
// series, estimated with the Bartlett (Newey-West) kernel:
//   v = 1 + 2 sum_{j=1..L} (1 - j / (L + 1)) rho_j,   rho_j = gamma_j / gamma_0
// (autocovariances about the sample mean, divided by n). Bandwidth: Andrews' (1991, Econometrica
// 59, 817-858) AR(1) plug-in rule for the Bartlett kernel, L = ceil(1.1447 (a n)^(1/3)),
// a = 4 rho^2 / ((1 - rho)^2 (1 + rho)^2), rho the lag-1 autocorrelation clamped to [-0.97, 0.97];
// L is capped at min(n / 4, kMaxBartlettLag) (the cost is O(n L)). Non-finite values are skipped.
// Returns 1 when fewer than 16 finite values remain or the variance is 0, and never less than
// kMinVarianceRatio (a negative-correlated residual, e.g. a signal minus its rolling mean, has v
// well below 1; the floor keeps k / sqrt(v) bounded).
inline constexpr int64_t kMaxBartlettLag = 1000;
inline constexpr double kMinVarianceRatio = 0.05;
double LongRunVarianceRatio(std::span<const double> values);
// The same with a given bandwidth L >= 0 (L = 0: v = 1).
double LongRunVarianceRatio(std::span<const double> values, int64_t bandwidth);
// The bandwidth LongRunVarianceRatio(values) uses.
int64_t BartlettBandwidth(std::span<const double> values);

// Predicted false alarms per hour of armed time of the two-sided CUSUM with delta = t_det * sigma,
// decision lambda * delta, at sample_rate_hz, for Gaussian residuals with long-run variance ratio
// `variance_ratio` (1: white): k = t_det / sqrt(v), h = lambda * t_det / sqrt(v),
//   rate = FalseAlarmsPerHour(TwoSidedArl(CusumArl(k, h), CusumArl(k, h)), sample_rate_hz).
// Decreasing in lambda and in t_det. NaN for non-positive or non-finite inputs.
double PredictedFalseAlarmsPerHour(double lambda, double t_det, double sample_rate_hz, double variance_ratio = 1.0);

// The smallest lambda in [kMinLambda, kMaxLambda] whose PredictedFalseAlarmsPerHour is <= the
// target: bracketed about Siegmund's closed-form answer, then false position (Illinois) with
// bisection safeguards on the monotone prediction, to a relative width of 1e-6; the upper end of
// the final bracket is returned, so the promise holds. kMinLambda when even that meets the target.
// Costs about 20 ms (about eight chain solves): call it once, when a detector is created.
// Errors, InvalidArgumentError naming the field:
//   "target_false_alarms_per_hour: must be > 0 and finite, got ..."
//   "sample_rate_hz: must be > 0 and finite, got ..."   "t_det: must be > 0 and finite, got ..."
//   "variance_ratio: must be > 0 and finite, got ..."
// and, when no lambda <= kMaxLambda meets it, "target_false_alarms_per_hour: ... needs lambda >
// 1000 at t_det = ...; raise t_det".
inline constexpr double kMinLambda = 0.01;
inline constexpr double kMaxLambda = 1000.0;
absl::StatusOr<double> LambdaForFalseAlarmRate(double target_per_hour, double sample_rate_hz, double t_det,
                                               double variance_ratio = 1.0);

}  // namespace hotfire

#endif  // HOTFIRE_RUN_LENGTH_H_
