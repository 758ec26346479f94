#include "hotfire/run_length.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "Eigen/Dense"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace hotfire {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool PositiveFinite(double x) { return std::isfinite(x) && x > 0.0; }

// P(a < X <= b) for X ~ N(0, 1), from whichever tail keeps the digits (b > a).
double NormalProbability(double a, double b) {
  if (a > 0.0) return 0.5 * (std::erfc(a / std::sqrt(2.0)) - std::erfc(b / std::sqrt(2.0)));  // Q(a) - Q(b)
  return 0.5 * (std::erfc(-b / std::sqrt(2.0)) - std::erfc(-a / std::sqrt(2.0)));             // Phi(b) - Phi(a)
}

double NormalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

std::vector<double> FiniteValues(std::span<const double> values) {
  std::vector<double> finite;
  finite.reserve(values.size());
  for (double v : values) {
    if (std::isfinite(v)) finite.push_back(v);
  }
  return finite;
}

constexpr size_t kMinLongRunValues = 16;

// Autocovariances gamma_0..gamma_lags about the mean, divided by n. Computed chunk by chunk (the
// chunk and the `lags` values before it stay in cache while every lag is summed) with four
// partial sums per lag (so the compiler can keep them in flight without reassociating): O(n L)
// multiply-adds at the machine's arithmetic rate rather than L passes over memory.
std::vector<double> Autocovariances(const std::vector<double>& x, int64_t lags) {
  const int64_t n = static_cast<int64_t>(x.size());
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(n);
  std::vector<double> centred(n);
  for (int64_t i = 0; i < n; ++i) centred[i] = x[i] - mean;
  std::vector<double> gamma(static_cast<size_t>(lags) + 1, 0.0);
  constexpr int64_t kChunk = 2048;
  const double* c = centred.data();
  for (int64_t begin = 0; begin < n; begin += kChunk) {
    const int64_t end = std::min(n, begin + kChunk);
    for (int64_t j = 0; j <= lags; ++j) {
      const int64_t from = std::max(begin, j);
      double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
      int64_t i = from;
      for (; i + 4 <= end; i += 4) {
        s0 += c[i] * c[i - j];
        s1 += c[i + 1] * c[i + 1 - j];
        s2 += c[i + 2] * c[i + 2 - j];
        s3 += c[i + 3] * c[i + 3 - j];
      }
      for (; i < end; ++i) s0 += c[i] * c[i - j];
      gamma[j] += (s0 + s1) + (s2 + s3);
    }
  }
  for (double& g : gamma) g /= static_cast<double>(n);
  return gamma;
}

int64_t BandwidthOf(const std::vector<double>& x) {
  const std::vector<double> gamma = Autocovariances(x, 1);
  if (!(gamma[0] > 0.0)) return 0;
  const double rho = std::clamp(gamma[1] / gamma[0], -0.97, 0.97);
  const double a = 4.0 * rho * rho / ((1.0 - rho) * (1.0 - rho) * (1.0 + rho) * (1.0 + rho));
  const double n = static_cast<double>(x.size());
  // Andrews (1991), Bartlett kernel: L = 1.1447 (a n)^(1/3).
  const int64_t lag = static_cast<int64_t>(std::ceil(1.1447 * std::cbrt(a * n)));
  return std::clamp<int64_t>(lag, 0, std::min<int64_t>(static_cast<int64_t>(x.size()) / 4, kMaxBartlettLag));
}

double RatioOf(const std::vector<double>& x, int64_t bandwidth) {
  if (x.size() < kMinLongRunValues || bandwidth <= 0) return 1.0;
  bandwidth = std::min<int64_t>(bandwidth, static_cast<int64_t>(x.size()) - 1);
  const std::vector<double> gamma = Autocovariances(x, bandwidth);
  if (!(gamma[0] > 0.0)) return 1.0;
  double v = 1.0;
  for (int64_t j = 1; j <= bandwidth; ++j) {
    const double weight = 1.0 - static_cast<double>(j) / static_cast<double>(bandwidth + 1);  // Bartlett
    v += 2.0 * weight * gamma[j] / gamma[0];
  }
  return std::max(v, kMinVarianceRatio);
}

}  // namespace

double SiegmundArl(double k, double h) {
  if (!std::isfinite(k) || !std::isfinite(h) || k < 0.0 || h < 0.0) return kNaN;
  const double b = h + 1.166;
  const double delta = -k;  // in-control drift of z - k
  const double x = 2.0 * delta * b;
  if (std::abs(x) < 1e-6) return b * b;  // the Delta -> 0 limit; the closed form cancels there
  // (exp(-x) + x - 1) / (2 Delta^2), Siegmund (1985).
  return (std::expm1(-x) + x) / (2.0 * delta * delta);
}

double MarkovChainArl(double k, double h, int states) {
  if (!std::isfinite(k) || !std::isfinite(h) || k < 0.0 || h < 0.0 || states < 2 || states > kMaxMarkovStates) {
    return kNaN;
  }
  if (h == 0.0) return 1.0 / (0.5 * std::erfc(k / std::sqrt(2.0)));  // alarm as soon as z > k
  const int m = states;
  const double w = 2.0 * h / (2.0 * m - 1.0);  // Brook & Evans (1972): state i at S = i w
  // From state i to j >= 1: z - k in ((j - i - 1/2) w, (j - i + 1/2) w], which depends on j - i
  // only: the 2m - 1 band probabilities are computed once.
  std::vector<double> band(2 * m - 1);
  for (int d = -(m - 1); d <= m - 1; ++d) band[d + m - 1] = NormalProbability((d - 0.5) * w + k, (d + 0.5) * w + k);
  Eigen::MatrixXd a = Eigen::MatrixXd::Identity(m, m);
  for (int i = 0; i < m; ++i) {
    a(i, 0) -= NormalCdf(0.5 * w - i * w + k);  // S(t) = i w + z - k <= w / 2
    for (int j = 1; j < m; ++j) a(i, j) -= band[j - i + m - 1];
  }
  const Eigen::VectorXd arl = a.partialPivLu().solve(Eigen::VectorXd::Ones(m));  // (I - R) L = 1
  return arl(0);
}

double CusumArl(double k, double h) {
  // The chain's error falls as 1/m^2 (w = 2h / (2m - 1)): Richardson's extrapolation from m and m/2
  // removes the leading term (1.4 % at k = 0.5, h = 20 for m = 200 alone; < 1e-4 combined).
  const double fine = MarkovChainArl(k, h, kDefaultMarkovStates);
  const double coarse = MarkovChainArl(k, h, kDefaultMarkovStates / 2);
  const double markov = (4.0 * fine - coarse) / 3.0;
  if (std::isfinite(markov) && markov > 0.0 && fine > 0.0 && coarse > 0.0 && markov <= kMarkovArlLimit) return markov;
  return SiegmundArl(k, h);
}

double TwoSidedArl(double arl_upper, double arl_lower) { return 1.0 / (1.0 / arl_upper + 1.0 / arl_lower); }

double FalseAlarmsPerHour(double arl_two_sided, double sample_rate_hz) {
  return 3600.0 * sample_rate_hz / arl_two_sided;
}

double LongRunVarianceRatio(std::span<const double> values) {
  const std::vector<double> x = FiniteValues(values);
  if (x.size() < kMinLongRunValues) return 1.0;
  return RatioOf(x, BandwidthOf(x));
}

double LongRunVarianceRatio(std::span<const double> values, int64_t bandwidth) {
  return RatioOf(FiniteValues(values), bandwidth);
}

int64_t BartlettBandwidth(std::span<const double> values) {
  const std::vector<double> x = FiniteValues(values);
  if (x.size() < kMinLongRunValues) return 0;
  return BandwidthOf(x);
}

double PredictedFalseAlarmsPerHour(double lambda, double t_det, double sample_rate_hz, double variance_ratio) {
  if (!PositiveFinite(lambda) || !PositiveFinite(t_det) || !PositiveFinite(sample_rate_hz) ||
      !PositiveFinite(variance_ratio)) {
    return kNaN;
  }
  // z scaled by sigma / sigma_LR: k and h in units of the long-run standard deviation.
  const double scale = 1.0 / std::sqrt(variance_ratio);
  const double k = t_det * scale;
  const double h = lambda * t_det * scale;
  const double one_sided = CusumArl(k, h);
  return FalseAlarmsPerHour(TwoSidedArl(one_sided, one_sided), sample_rate_hz);
}

absl::StatusOr<double> LambdaForFalseAlarmRate(double target_per_hour, double sample_rate_hz, double t_det,
                                               double variance_ratio) {
  if (!PositiveFinite(target_per_hour)) {
    return absl::InvalidArgumentError(
        absl::StrCat("target_false_alarms_per_hour: must be > 0 and finite, got ", target_per_hour));
  }
  if (!PositiveFinite(sample_rate_hz)) {
    return absl::InvalidArgumentError(absl::StrCat("sample_rate_hz: must be > 0 and finite, got ", sample_rate_hz));
  }
  if (!PositiveFinite(t_det)) {
    return absl::InvalidArgumentError(absl::StrCat("t_det: must be > 0 and finite, got ", t_det));
  }
  if (!PositiveFinite(variance_ratio)) {
    return absl::InvalidArgumentError(absl::StrCat("variance_ratio: must be > 0 and finite, got ", variance_ratio));
  }
  // Each lambda's prediction is computed once (a chain solve costs milliseconds).
  std::vector<std::pair<double, double>> known;  // (lambda, rate)
  auto rate_at = [&](double lambda) {
    for (const auto& [l, r] : known) {
      if (l == lambda) return r;
    }
    const double r = PredictedFalseAlarmsPerHour(lambda, t_det, sample_rate_hz, variance_ratio);
    known.emplace_back(lambda, r);
    return r;
  };
  auto meets = [&](double lambda) { return rate_at(lambda) <= target_per_hour; };
  // A bracket about Siegmund's answer (closed form, so its bisection is cheap); the chain's answer
  // is within a factor of a few of it.
  auto siegmund_rate = [&](double lambda) {
    const double scale = 1.0 / std::sqrt(variance_ratio);
    return FalseAlarmsPerHour(SiegmundArl(t_det * scale, lambda * t_det * scale) / 2.0, sample_rate_hz);
  };
  double guess_lo = kMinLambda, guess_hi = kMaxLambda;
  for (int i = 0; i < 60; ++i) {
    const double mid = std::sqrt(guess_lo * guess_hi);
    (siegmund_rate(mid) <= target_per_hour ? guess_hi : guess_lo) = mid;
  }
  double lo = std::max(kMinLambda, guess_hi / 1.5);
  double hi = std::min(kMaxLambda, guess_hi * 1.5);
  while (meets(lo)) {
    if (lo == kMinLambda) return kMinLambda;
    hi = lo;
    lo = std::max(kMinLambda, lo / 2.0);
  }
  while (!meets(hi)) {
    if (hi == kMaxLambda) {
      return absl::InvalidArgumentError(absl::StrCat(
          "target_false_alarms_per_hour: ", target_per_hour, " per hour at ", sample_rate_hz, " Hz needs lambda > ",
          kMaxLambda, " at t_det = ", t_det, " (variance ratio ", variance_ratio, "); raise t_det"));
    }
    lo = hi;
    hi = std::min(kMaxLambda, hi * 2.0);
  }
  // Invariant: lo fails, hi meets. The log of the rate is smooth and decreasing in log lambda, so
  // false position on it (Illinois variant) brackets the answer in a few steps; two steps that do
  // not halve the bracket are followed by a bisection.
  auto excess = [&](double log_lambda) {
    const double rate = rate_at(std::exp(log_lambda));
    return rate > 0.0 ? std::log(rate) - std::log(target_per_hour) : -1e3;
  };
  double f_lo = std::log(rate_at(lo)) - std::log(target_per_hour);
  double f_hi = rate_at(hi) > 0.0 ? std::log(rate_at(hi)) - std::log(target_per_hour) : -1e3;
  lo = std::log(lo);
  hi = std::log(hi);
  int side = 0;  // which end the last false-position step moved: -1 lo, +1 hi
  bool bisect = false;
  int stalls = 0;
  // Done when the bracket is 1e-6 wide relative to lambda, or when hi's rate is within 1e-9
  // (relative) of the target, which is closer than that (the rate falls at least as fast as lambda
  // rises).
  for (int iteration = 0; iteration < 200 && std::exp(hi) - std::exp(lo) > 1e-6 * std::exp(hi) && f_hi < -1e-9;
       ++iteration) {
    const double width = hi - lo;
    double x = bisect ? 0.5 * (lo + hi) : hi - f_hi * (hi - lo) / (f_hi - f_lo);
    if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
    const double f = excess(x);
    if (f <= 0.0) {
      hi = x;
      f_hi = f;
      if (side == 1) f_lo *= 0.5;
      side = 1;
    } else {
      lo = x;
      f_lo = f;
      if (side == -1) f_hi *= 0.5;
      side = -1;
    }
    // Bisect after two false-position steps that together did not halve the bracket.
    stalls = hi - lo > 0.7 * width ? stalls + 1 : 0;
    bisect = stalls >= 2;
    if (bisect) stalls = 0;
  }
  // The lambda hi stands for was tested as exp(hi): return that very number.
  hi = std::exp(hi);
  while (!meets(hi)) hi = std::nextafter(hi, kMaxLambda);  // not reached: exp(hi) was tested
  return hi;
}

}  // namespace hotfire
