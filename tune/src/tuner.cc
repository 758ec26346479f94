#include "hotfire/tune/tuner.h"


#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <mutex>
#include <random>
#include <thread>
#include <tuple>
#include <utility>
#include <variant>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "hotfire/detector_kind.h"
#include "hotfire/run_length.h"
#include "hotfire/tune/block_bootstrap.h"
#include "hotfire/tune/candidate_evaluator.h"
#include "hotfire/tune/residual_series.h"

namespace hotfire::tune {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int64_t kMinAlarmsToCount = 10;      // alarms in the data for an empirical rate to count
constexpr double kDetectedFraction = 0.9;      // MinimumDetectable: share of injections flagged in time
constexpr size_t kLongRunSamples = 1'000'000;  // StatsOf: beyond this, the variance ratio from windows
constexpr size_t kLongRunWindows = 8;

// Runs fn(0 .. n-1) on up to `threads` threads (each index once).
void ParallelFor(int n, int threads, const std::function<void(int)>& fn) {
  threads = std::clamp(threads, 1, std::max(1, n));
  if (threads == 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<int> next{0};
  std::vector<std::thread> workers;
  for (int t = 0; t < threads; ++t) {
    workers.emplace_back([&] {
      for (int i = next++; i < n; i = next++) fn(i);
    });
  }
  for (std::thread& w : workers) w.join();
}

// The lambda grid of the fault-free pass: geometric, 0.05 .. 500.
std::vector<double> LambdaGrid() {
  std::vector<double> grid;
  constexpr int kPoints = 61;
  for (int i = 0; i < kPoints; ++i) grid.push_back(0.05 * std::pow(1e4, static_cast<double>(i) / (kPoints - 1)));
  return grid;
}


struct Stats {
  double std = 0.0;
  double variance_ratio = 1.0;
  int64_t lag = 0;
  std::vector<double> pooled;  // armed, available residuals of every recording, in order
};

Stats StatsOf(const std::vector<ResidualSeries>& series) {
  Stats stats;
  for (const ResidualSeries& s : series) {
    for (int64_t i = 0; i < s.size(); ++i) {
      if (s.armed[i] && s.use[i] == SampleUse::kAvailable) stats.pooled.push_back(s.residual[i]);
    }
  }
  if (stats.pooled.size() < 2) return stats;
  double mean = 0.0;
  for (double r : stats.pooled) mean += r;
  mean /= static_cast<double>(stats.pooled.size());
  double ss = 0.0;
  for (double r : stats.pooled) ss += (r - mean) * (r - mean);
  stats.std = std::sqrt(ss / static_cast<double>(stats.pooled.size()));
  // Over an hour of data the O(n L) estimate costs seconds per generator setting: beyond
  // kLongRunSamples it is the mean over kLongRunWindows evenly spaced contiguous windows of
  // kLongRunSamples / kLongRunWindows samples each (their own bandwidths; the lags of a residual's
  // correlation are far shorter than a window).
  const size_t n = stats.pooled.size();
  if (n <= kLongRunSamples) {
    stats.lag = BartlettBandwidth(stats.pooled);
    stats.variance_ratio = LongRunVarianceRatio(stats.pooled, stats.lag);
    return stats;
  }
  const size_t length = kLongRunSamples / kLongRunWindows;
  double sum = 0.0;
  for (size_t w = 0; w < kLongRunWindows; ++w) {
    const size_t begin = w * (n - length) / (kLongRunWindows - 1);
    const std::span<const double> window(stats.pooled.data() + begin, length);
    const int64_t lag = BartlettBandwidth(window);
    stats.lag = std::max(stats.lag, lag);
    sum += LongRunVarianceRatio(window, lag);
  }
  stats.variance_ratio = sum / kLongRunWindows;
  return stats;
}

// Injection positions per recording: armed, available samples at least `margin` samples into an
// armed stretch with the whole horizon still armed, spread evenly over all recordings.
std::vector<std::vector<int64_t>> PickPositions(const std::vector<ResidualSeries>& series, int count, int64_t margin,
                                                int64_t horizon) {
  auto eligible = [&](const ResidualSeries& s, int64_t i, int64_t stretch_start) {
    return s.armed[i] && s.use[i] == SampleUse::kAvailable && i - stretch_start >= margin && i + horizon < s.size() &&
           s.armed[i + horizon];
  };
  auto scan = [&](const std::function<void(size_t, int64_t)>& visit) {
    for (size_t k = 0; k < series.size(); ++k) {
      int64_t stretch_start = 0;
      for (int64_t i = 0; i < series[k].size(); ++i) {
        if (!series[k].armed[i]) {
          stretch_start = i + 1;
          continue;
        }
        if (eligible(series[k], i, stretch_start)) visit(k, i);
      }
    }
  };
  int64_t total = 0;
  scan([&](size_t, int64_t) { ++total; });
  std::vector<std::vector<int64_t>> positions(series.size());
  if (total == 0 || count <= 0) return positions;
  int64_t ordinal = 0;
  int picked = 0;
  scan([&](size_t k, int64_t i) {
    if (picked < count && ordinal == static_cast<int64_t>((picked + 0.5) * static_cast<double>(total) / count)) {
      positions[k].push_back(i);
      ++picked;
    }
    ++ordinal;
  });
  return positions;
}

struct Candidate {
  DeltaConfig delta;
  double lambda = 0.0;
  bool feasible = false;
  std::string why;  // when infeasible
  double objective = std::numeric_limits<double>::infinity();
  double mean_step_delay_s = 0.0;
  double mean_ramp_delay_s = 0.0;
  double lambda_theory = 0.0;
  double lambda_data = 0.0;
  double calibration = 1.0;
  double theory_rate = 0.0;
  // The generator setting it was found with (RLS; unset: the base's).
  std::optional<double> forgetting_factor;
  std::optional<int64_t> reference_samples;
};

// The theory's answers, memoised: candidates sharing t_det and the generator ask the same
// questions, and each answer costs chain solves of a few milliseconds. Thread-safe.
class TheoryCache {
 public:
  double Rate(double lambda, double k, double v, double fs) {
    const std::tuple<double, double, double> key{lambda, k, v};
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (auto it = rates_.find(key); it != rates_.end()) return it->second;
    }
    const double rate = PredictedFalseAlarmsPerHour(lambda, k, fs, v);
    std::lock_guard<std::mutex> lock(mutex_);
    rates_.emplace(key, rate);
    return rate;
  }
  absl::StatusOr<double> Lambda(double target, double k, double v, double fs) {
    const std::tuple<double, double, double> key{target, k, v};
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (auto it = lambdas_.find(key); it != lambdas_.end()) return it->second;
    }
    absl::StatusOr<double> lambda = LambdaForFalseAlarmRate(target, fs, k, v);
    std::lock_guard<std::mutex> lock(mutex_);
    lambdas_.emplace(key, lambda);
    return lambda;
  }

 private:
  std::mutex mutex_;
  std::map<std::tuple<double, double, double>, double> rates_;
  std::map<std::tuple<double, double, double>, absl::StatusOr<double>> lambdas_;
};

struct Context {
  TheoryCache* theory;
  const TuneOptions* options;
  double fs;
  double design_step;
  double design_ramp;
  std::vector<double> lambdas;
  bool keep_lambda;
  double base_lambda;
  CusumConfig cusum;
};

// The theory's reference value k (in residual std) for a delta method.
double ReferenceValue(const DeltaConfig& delta, double residual_std) {
  if (delta.method == DeltaMethod::kFixed) return residual_std > 0 ? delta.fixed_delta / residual_std : kNaN;
  return delta.t_det;  // kMaxAbs: t_det * max|r| >= t_det * sigma, so the theory errs on the safe side
}

// Mean delay over the injections (alternating sign); misses count as 2 x horizon.
double MeanDelay(const std::vector<FaultFreePass>& passes, DesignFault::Shape shape, double size, double lambda,
                 int64_t horizon, double horizon_s) {
  double sum = 0.0;
  int counted = 0;
  int k = 0;
  for (const FaultFreePass& pass : passes) {
    for (int64_t j = 0; j < pass.injection_count(); ++j, ++k) {
      const double d = pass.Delay(j, DesignFault{shape, k % 2 == 0 ? size : -size}, lambda, horizon);
      if (std::isnan(d)) continue;
      sum += std::isinf(d) ? 2.0 * horizon_s : d;
      ++counted;
    }
  }
  return counted == 0 ? std::numeric_limits<double>::infinity() : sum / counted;
}

double FractionWithin(const std::vector<FaultFreePass>& passes, DesignFault::Shape shape, double size, double lambda,
                      double deadline_s, double fs) {
  const int64_t horizon = static_cast<int64_t>(std::floor(deadline_s * fs)) + 1;
  int detected = 0, counted = 0, k = 0;
  for (const FaultFreePass& pass : passes) {
    for (int64_t j = 0; j < pass.injection_count(); ++j, ++k) {
      const double d = pass.Delay(j, DesignFault{shape, k % 2 == 0 ? size : -size}, lambda, horizon);
      if (std::isnan(d)) continue;
      ++counted;
      detected += d <= deadline_s + 1e-12;
    }
  }
  return counted == 0 ? 0.0 : static_cast<double>(detected) / counted;
}

double SmallestDetected(const std::vector<FaultFreePass>& passes, DesignFault::Shape shape, double lambda,
                        double deadline_s, double fs, double sigma) {
  double lo = 0.01 * sigma, hi = 100.0 * sigma;
  if (!(sigma > 0.0) || FractionWithin(passes, shape, hi, lambda, deadline_s, fs) < kDetectedFraction) return kNaN;
  if (FractionWithin(passes, shape, lo, lambda, deadline_s, fs) >= kDetectedFraction) return lo;
  for (int i = 0; i < 16; ++i) {  // bisection in log size, to a factor of ~1.02
    const double mid = std::sqrt(lo * hi);
    (FractionWithin(passes, shape, mid, lambda, deadline_s, fs) >= kDetectedFraction ? hi : lo) = mid;
  }
  return hi;
}

// Step 2 and 3 of tuner.h for one threshold candidate.
Candidate Evaluate(const Context& ctx, const std::vector<ResidualSeries>& series,
                   const std::vector<std::vector<int64_t>>& positions, const Stats& stats, DeltaConfig delta) {
  const TuneOptions& o = *ctx.options;
  Candidate c;
  c.delta = delta;
  std::vector<FaultFreePass> passes;
  std::vector<int64_t> runs(ctx.lambdas.size(), 0);
  int64_t monitoring = 0;
  for (size_t k = 0; k < series.size(); ++k) {
    absl::StatusOr<FaultFreePass> pass = FaultFreePass::Run(series[k], delta, ctx.cusum, ctx.lambdas, positions[k]);
    if (!pass.ok()) {
      c.why = std::string(pass.status().message());
      return c;
    }
    for (size_t l = 0; l < runs.size(); ++l) runs[l] += pass->runs_per_lambda()[l];
    monitoring += pass->monitoring_samples();
    passes.push_back(*std::move(pass));
  }
  const double hours = static_cast<double>(monitoring) / ctx.fs / 3600.0;
  if (!(hours > 0.0)) {
    c.why = "no armed samples with delta ready";
    return c;
  }
  const double target = o.target_false_alarms_per_hour;
  const double k_ref = ReferenceValue(delta, stats.std);
  // Calibration: the theory against the data at the three largest lambdas with enough alarms.
  int used = 0;
  for (size_t l = ctx.lambdas.size(); l-- > 0 && used < 3;) {
    if (runs[l] < kMinAlarmsToCount) continue;
    const double theory = ctx.theory->Rate(ctx.lambdas[l], k_ref, stats.variance_ratio, ctx.fs);
    if (theory > 0.0) c.calibration = std::max(c.calibration, runs[l] / hours / theory);
    ++used;
  }
  absl::StatusOr<double> lambda_theory =
      ctx.theory->Lambda(target / c.calibration, k_ref, stats.variance_ratio, ctx.fs);
  // The data: the smallest grid lambda from which on the empirical rate stays <= target.
  size_t first_ok = ctx.lambdas.size();
  for (size_t l = ctx.lambdas.size(); l-- > 0;) {
    if (runs[l] / hours > target) break;
    first_ok = l;
  }
  if (ctx.keep_lambda) {
    c.lambda = ctx.base_lambda;
  } else {
    if (!lambda_theory.ok()) {
      c.why = std::string(lambda_theory.status().message());
      return c;
    }
    if (first_ok == ctx.lambdas.size()) {
      c.why = absl::StrFormat("%d alarms in %.3g h at lambda = %g", runs.back(), hours, ctx.lambdas.back());
      return c;
    }
    c.lambda_theory = *lambda_theory;
    c.lambda_data = ctx.lambdas[first_ok];
    c.lambda = std::max(c.lambda_theory, c.lambda_data);
  }
  c.theory_rate = ctx.theory->Rate(c.lambda, k_ref, stats.variance_ratio, ctx.fs);
  const int64_t horizon = static_cast<int64_t>(std::llround(o.horizon_s * ctx.fs));
  c.mean_step_delay_s = MeanDelay(passes, DesignFault::Shape::kStep, ctx.design_step, c.lambda, horizon, o.horizon_s);
  c.mean_ramp_delay_s = MeanDelay(passes, DesignFault::Shape::kRamp, ctx.design_ramp, c.lambda, horizon, o.horizon_s);
  c.objective = c.mean_step_delay_s + c.mean_ramp_delay_s;
  c.feasible = std::isfinite(c.objective);
  if (!c.feasible) c.why = "no injection position";
  return c;
}

absl::StatusOr<std::vector<ResidualSeries>> RecordAll(const RunConfig& config, int detector,
                                                      std::span<const Recording> recordings,
                                                      std::span<const std::string> names) {
  std::vector<ResidualSeries> series;
  for (size_t k = 0; k < recordings.size(); ++k) {
    absl::StatusOr<ResidualSeries> s = RecordResidual(config, detector, recordings[k], names[k]);
    if (!s.ok()) return s.status();
    series.push_back(*std::move(s));
  }
  return series;
}

bool Kept(const TuneOptions& o, const std::string& detector, const std::string& field) {
  return o.keep.count(field) > 0 || o.keep.count(detector + ":" + field) > 0;
}

double SizeFor(const std::map<std::string, double>& sizes, const std::string& name, double fallback) {
  if (auto it = sizes.find(name); it != sizes.end()) return it->second;
  if (auto it = sizes.find(""); it != sizes.end()) return it->second;
  return fallback;
}

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const double position = p * static_cast<double>(values.size() - 1);
  const size_t below = static_cast<size_t>(std::floor(position));
  const size_t above = std::min(values.size() - 1, below + 1);
  return values[below] + (position - below) * (values[above] - values[below]);
}

// The generator's configuration with an RLS setting applied.
RunConfig WithGenerator(const RunConfig& base, int d, std::optional<double> forgetting,
                        std::optional<int64_t> reference) {
  RunConfig config = base;
  if (auto* rls = std::get_if<RlsResidualConfig>(&config.detectors[d].kind)) {
    if (forgetting) rls->forgetting_factor = *forgetting;
    if (reference) rls->reference.reference_samples = *reference;
  }
  return config;
}

DetectorTuning TuneDetector(const RunConfig& base, int d, std::span<const Recording> recordings,
                            std::span<const std::string> names, const TuneOptions& o) {
  const DetectorConfig& detector = base.detectors[d];
  DetectorTuning t;
  t.name = detector.name;
  t.index = d;
  t.kind = std::string(DetectorKindName(detector));
  t.delta = detector.delta;
  t.cusum = detector.cusum;
  if (!UsesCusum(KindOf(detector))) {
    t.skip_reason = absl::StrCat("a ", t.kind, " decides by its own rule: it has no CUSUM to tune");
    return t;
  }
  if (detector.cusum.restart_after_detection || detector.delta.freeze_while_flagged) {
    t.skip_reason =
        "restart_after_detection / freeze_while_flagged: flags feed back into the sums, which tune's "
        "one-pass lambda search does not model yet";
    return t;
  }
  if (detector.hold.enabled || detector.cusum.sum_cap > 0.0) {
    // On fault-free data a hold engages only at a false alarm or a near one, so the rate is
    // that of the unheld detector; on a design fault the hold freezes delta as the sums build,
    // so the delay with it is no longer than the one measured without it.
    t.notes.push_back("hold and sum_cap are evaluated as off: the false-alarm rate is the unheld one, and the "
                      "design-fault delays are upper bounds of the held detector's");
  }
  const double fs = base.sample_rate_hz;
  absl::StatusOr<std::vector<ResidualSeries>> series = RecordAll(base, d, recordings, names);
  if (!series.ok()) {
    t.skip_reason = std::string(series.status().message());
    return t;
  }
  t.generator_settings = 1;
  Stats stats = StatsOf(*series);
  t.residual_std = stats.std;
  t.variance_ratio = stats.variance_ratio;
  t.bartlett_lag = stats.lag;
  if (!(stats.std > 0.0)) {
    t.refusal =
        absl::StrFormat("detector '%s': no armed, available residual with a spread in the recordings", detector.name);
    return t;
  }

  TheoryCache theory;
  Context ctx;
  ctx.theory = &theory;
  ctx.options = &o;
  ctx.fs = fs;
  ctx.design_step = SizeFor(o.design_step, detector.name, kDefaultStepSigmas * stats.std);
  ctx.design_ramp = SizeFor(o.design_ramp_per_s, detector.name, kDefaultRampSigmasPerS * stats.std);
  ctx.lambdas = LambdaGrid();
  ctx.keep_lambda = Kept(o, detector.name, "lambda");
  ctx.base_lambda = detector.cusum.lambda;
  ctx.cusum = detector.cusum;
  t.design_step = ctx.design_step;
  t.design_ramp_per_s = ctx.design_ramp;

  // Stage 1: the threshold grid on the base generator.
  const bool keep_method = Kept(o, detector.name, "method");
  std::vector<DeltaConfig> grid;
  auto values_or = [&](const char* field, const std::vector<double>& values, double given) {
    return Kept(o, detector.name, field) ? std::vector<double>{given} : values;
  };
  std::vector<double> theta_samples;
  for (double s : o.theta_s_grid) theta_samples.push_back(std::max(2.0, std::round(s * fs)));
  for (double t_det : values_or("t_det", o.t_det_grid, detector.delta.t_det)) {
    for (double theta : values_or("theta", theta_samples, static_cast<double>(detector.delta.theta_samples))) {
      for (double alpha : values_or("alpha", o.alpha_grid, detector.delta.alpha)) {
        DeltaConfig delta = detector.delta;
        if (!keep_method) delta.method = DeltaMethod::kStandardDeviation;
        delta.t_det = t_det;
        delta.theta_samples = static_cast<int64_t>(theta);
        delta.alpha = alpha;
        if (!Kept(o, detector.name, "floor")) delta.floor = 0.0;
        grid.push_back(delta);
      }
    }
  }
  int64_t max_theta = 0;
  for (const DeltaConfig& g : grid) max_theta = std::max(max_theta, g.theta_samples + g.guard_samples);
  const int64_t horizon = static_cast<int64_t>(std::llround(o.horizon_s * fs));
  const int64_t margin = max_theta + static_cast<int64_t>(std::llround(2.0 * fs));
  std::vector<std::vector<int64_t>> positions = PickPositions(*series, o.injections, margin, horizon);

  std::vector<Candidate> results(grid.size());
  ParallelFor(static_cast<int>(grid.size()), o.threads,
              [&](int i) { results[i] = Evaluate(ctx, *series, positions, stats, grid[i]); });
  t.candidates = static_cast<int>(grid.size());
  auto by_objective = [](const Candidate& a, const Candidate& b) {
    if (a.feasible != b.feasible) return a.feasible;
    if (a.objective != b.objective) return a.objective < b.objective;
    return a.theory_rate < b.theory_rate;
  };
  std::stable_sort(results.begin(), results.end(), by_objective);

  // Stage 2 (RLS): the generator grid with the three best threshold candidates.
  const bool rls = t.kind == "rls";
  if (rls && !(Kept(o, detector.name, "forgetting_factor") && Kept(o, detector.name, "reference"))) {
    const auto& base_rls = std::get<RlsResidualConfig>(detector.kind);
    std::vector<std::pair<std::optional<double>, std::optional<int64_t>>> settings;
    for (double f : values_or("forgetting_factor", o.forgetting_grid, base_rls.forgetting_factor)) {
      for (double ref : values_or("reference", o.reference_s_grid, -1.0)) {
        const std::optional<int64_t> samples =
            ref < 0 ? std::nullopt : std::optional<int64_t>(std::max<int64_t>(1, std::llround(ref * fs)));
        if (f == base_rls.forgetting_factor && (!samples || *samples == base_rls.reference.reference_samples)) continue;
        settings.emplace_back(f, samples);
      }
    }
    std::vector<Candidate> top;
    for (const Candidate& c : results) {
      if (c.feasible && top.size() < 3) top.push_back(c);
    }
    std::vector<std::vector<Candidate>> stage2(settings.size());
    // One generator run per setting; a thread each, so at most `threads` series are held at once.
    ParallelFor(static_cast<int>(settings.size()), o.threads, [&](int i) {
      const RunConfig config = WithGenerator(base, d, settings[i].first, settings[i].second);
      absl::StatusOr<std::vector<ResidualSeries>> s = RecordAll(config, d, recordings, names);
      if (!s.ok()) return;
      const Stats st = StatsOf(*s);
      const std::vector<std::vector<int64_t>> pos = PickPositions(*s, o.injections, margin, horizon);
      for (const Candidate& c : top) {
        Candidate e = Evaluate(ctx, *s, pos, st, c.delta);
        e.forgetting_factor = settings[i].first;
        e.reference_samples = settings[i].second;
        stage2[i].push_back(e);
      }
    });
    for (auto& s : stage2) {
      for (Candidate& c : s) results.push_back(std::move(c));
    }
    t.generator_settings += static_cast<int>(settings.size());
    t.candidates += static_cast<int>(settings.size() * top.size());
    std::stable_sort(results.begin(), results.end(), by_objective);
  }

  // Step 4 and 5: the best candidates in turn, checked exactly and by the bootstrap.
  std::string last_failure;
  for (size_t attempt = 0; attempt < std::min<size_t>(5, results.size()); ++attempt) {
    const Candidate& best = results[attempt];
    if (!best.feasible) {
      if (last_failure.empty()) last_failure = best.why;
      break;
    }
    std::vector<ResidualSeries> chosen_series;
    Stats chosen_stats;
    if (best.forgetting_factor || best.reference_samples) {
      absl::StatusOr<std::vector<ResidualSeries>> s =
          RecordAll(WithGenerator(base, d, best.forgetting_factor, best.reference_samples), d, recordings, names);
      if (!s.ok()) continue;
      chosen_series = *std::move(s);
      chosen_stats = StatsOf(chosen_series);
    } else {
      chosen_series = *series;
      chosen_stats = stats;
    }
    CusumConfig cusum = detector.cusum;
    cusum.lambda = best.lambda;
    DeltaConfig delta = best.delta;
    // The floor: the 1st percentile of the armed fault-free delta.
    if (!Kept(o, detector.name, "floor")) {
      std::vector<double> deltas;
      for (const ResidualSeries& s : chosen_series) {
        absl::StatusOr<ExactRun> run = EvaluateExact(s, delta, cusum, /*keep_deltas=*/true);
        if (run.ok()) deltas.insert(deltas.end(), run->deltas.begin(), run->deltas.end());
      }
      delta.floor = deltas.empty() ? 0.0 : Percentile(std::move(deltas), 0.01);
    }
    int64_t episodes = 0, monitoring = 0;
    for (const ResidualSeries& s : chosen_series) {
      absl::StatusOr<ExactRun> run = EvaluateExact(s, delta, cusum);
      if (!run.ok()) continue;
      episodes += run->episodes;
      monitoring += run->monitoring_samples;
    }
    const double hours = static_cast<double>(monitoring) / fs / 3600.0;
    const double target = o.target_false_alarms_per_hour;
    t.monitoring_hours = hours;
    if (hours * 3600.0 < o.min_monitoring_s) {
      t.refusal = absl::StrFormat(
          "detector '%s': %.1f s of armed fault-free data (delta ready), at least %.0f s are needed; record %.0f s "
          "more",
          detector.name, hours * 3600.0, o.min_monitoring_s, o.min_monitoring_s - hours * 3600.0);
      return t;
    }
    const double resolved = kMinAlarmsToCount / hours;  // the smallest rate the data can count
    if (target * o.max_extrapolation < resolved) {
      const double needed = kMinAlarmsToCount / (o.max_extrapolation * target);
      t.refusal = absl::StrFormat(
          "detector '%s': %.3g h of armed data resolve rates down to %.3g per hour (%d alarms); a target of %g per "
          "hour "
          "is more than %g times below that. Needs at least %.3g h of armed fault-free data",
          detector.name, hours, resolved, kMinAlarmsToCount, target, o.max_extrapolation, needed);
      return t;
    }
    // The bootstrap: resamples of the armed residual, replayed as one armed run each.
    const int64_t n = static_cast<int64_t>(chosen_stats.pooled.size());
    const int64_t block = std::max<int64_t>({static_cast<int64_t>(std::ceil(std::cbrt(static_cast<double>(n)))),
                                             4 * (chosen_stats.lag + 1), 2 * delta.theta_samples});
    const int64_t local_window = std::max<int64_t>(20 * delta.theta_samples, std::llround(10.0 * fs));
    const LocalScale scale = LocalMeanStd(chosen_stats.pooled, local_window);
    std::vector<double> rates(o.bootstrap_replicates, kNaN);
    ParallelFor(o.bootstrap_replicates, o.threads, [&](int b) {
      std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ULL + static_cast<uint64_t>(b) + 1);
      ResidualSeries resample;
      LocallyScaledResample(chosen_stats.pooled, scale, block, rng, &resample.residual);
      resample.t_ns.resize(n);
      for (int64_t i = 0; i < n; ++i) resample.t_ns[i] = static_cast<int64_t>(std::llround(i * 1e9 / fs));
      resample.use.assign(n, SampleUse::kAvailable);
      resample.armed.assign(n, 1);
      absl::StatusOr<ExactRun> run = EvaluateExact(resample, delta, cusum);
      if (run.ok() && run->monitoring_samples > 0) {
        rates[b] = run->episodes / (static_cast<double>(run->monitoring_samples) / fs / 3600.0);
      }
    });
    std::erase_if(rates, [](double r) { return std::isnan(r); });
    const double empirical = episodes / hours;
    const double low = Percentile(rates, 0.05), high = Percentile(rates, 0.95);
    const double half_width = rates.empty() ? 0.0 : 0.5 * (high - low);
    if (empirical > target && empirical - target > half_width) {
      last_failure = absl::StrFormat(
          "at t_det = %g, theta = %d, alpha = %g, lambda = %.4g: %d alarms in %.3g h = %.3g per hour, bootstrap 5-95 "
          "%% "
          "%.3g-%.3g",
          delta.t_det, delta.theta_samples, delta.alpha, cusum.lambda, episodes, hours, empirical, low, high);
      continue;
    }
    t.tuned = true;
    t.delta = delta;
    t.cusum = cusum;
    if (rls) {
      const auto& base_rls = std::get<RlsResidualConfig>(detector.kind);
      t.forgetting_factor = best.forgetting_factor.value_or(base_rls.forgetting_factor);
      t.reference_samples = best.reference_samples.value_or(base_rls.reference.reference_samples);
    }
    t.residual_std = chosen_stats.std;
    t.variance_ratio = chosen_stats.variance_ratio;
    t.bartlett_lag = chosen_stats.lag;
    t.empirical_episodes = episodes;
    t.empirical_rate_per_hour = empirical;
    t.calibration_factor = best.calibration;
    const double k_ref = ReferenceValue(delta, chosen_stats.std);
    t.theory_rate_per_hour = PredictedFalseAlarmsPerHour(cusum.lambda, k_ref, fs, chosen_stats.variance_ratio);
    t.promised_rate_per_hour = best.calibration * t.theory_rate_per_hour;
    if (best.lambda_data > best.lambda_theory) {
      // The data, not the theory, set lambda: this residual alarms more at large lambda than the
      // calibrated Gaussian theory says (heavier tails), so the promise is the data's.
      t.promised_rate_per_hour = std::max(t.promised_rate_per_hour, empirical);
      t.notes.push_back(absl::StrFormat(
          "lambda was set by the data (%.4g > %.4g from the calibrated theory): this residual raises more alarms at "
          "large lambda than Gaussian run-length theory predicts, so the promise rests on the empirical and bootstrap "
          "rates, not on the theory",
          best.lambda_data, best.lambda_theory));
    }
    t.lambda_theory = best.lambda_theory;
    t.lambda_data = best.lambda_data;
    t.bootstrap_replicates = static_cast<int>(rates.size());
    t.bootstrap_block_samples = block;
    if (!rates.empty()) {
      double sum = 0.0;
      for (double r : rates) sum += r;
      t.bootstrap_mean = sum / rates.size();
      t.bootstrap_low = low;
      t.bootstrap_high = high;
    }
    t.theory_based = hours < 1.0 / target;
    t.mean_step_delay_s = best.mean_step_delay_s;
    t.mean_ramp_delay_s = best.mean_ramp_delay_s;
    // Smallest faults detected in time, with the final setting (floor included).
    const std::vector<std::vector<int64_t>> pos = PickPositions(chosen_series, o.injections, margin, horizon);
    std::vector<FaultFreePass> passes;
    for (size_t k = 0; k < chosen_series.size(); ++k) {
      absl::StatusOr<FaultFreePass> p = FaultFreePass::Run(chosen_series[k], delta, cusum, ctx.lambdas, pos[k]);
      if (p.ok()) passes.push_back(*std::move(p));
    }
    const double sigma = chosen_stats.std;
    t.minimum.step_within_0_5_s = SmallestDetected(passes, DesignFault::Shape::kStep, cusum.lambda, 0.5, fs, sigma);
    t.minimum.step_within_2_s = SmallestDetected(passes, DesignFault::Shape::kStep, cusum.lambda, 2.0, fs, sigma);
    t.minimum.ramp_within_0_5_s = SmallestDetected(passes, DesignFault::Shape::kRamp, cusum.lambda, 0.5, fs, sigma);
    t.minimum.ramp_within_2_s = SmallestDetected(passes, DesignFault::Shape::kRamp, cusum.lambda, 2.0, fs, sigma);
    if (t.theory_based) {
      t.notes.push_back(absl::StrFormat(
          "%.3g h of armed data is shorter than the target's mean time between false alarms (%.3g h): the promise "
          "rests on the run-length theory (Markov chain, long-run variance ratio %.3g), checked against the data at "
          "smaller lambda where alarms are frequent enough to count (calibration factor %.3g)",
          hours, 1.0 / target, chosen_stats.variance_ratio, best.calibration));
    }
    if (attempt > 0) t.notes.push_back(absl::StrFormat("the %d better candidate(s) failed the data check", attempt));
    return t;
  }
  t.refusal = absl::StrFormat(
      "detector '%s': no setting meets %g false alarms per hour on these data (%s). Record more fault-free data of "
      "this circuit, or accept a higher target",
      detector.name, o.target_false_alarms_per_hour, last_failure.empty() ? "no feasible candidate" : last_failure);
  return t;
}

}  // namespace

bool TuneResult::AnyRefused() const {
  for (const DetectorTuning& d : detectors) {
    if (!d.refusal.empty()) return true;
  }
  return false;
}

absl::StatusOr<TuneResult> Tune(const RunConfig& base, std::span<const Recording> recordings,
                                std::span<const std::string> names, const TuneOptions& options) {
  if (!std::isfinite(options.target_false_alarms_per_hour) || options.target_false_alarms_per_hour <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("target_false_alarms_per_hour: must be > 0 and finite, got ",
                                                   options.target_false_alarms_per_hour));
  }
  if (recordings.empty()) return absl::InvalidArgumentError("recording: at least one fault-free recording is needed");
  if (names.size() != recordings.size()) return absl::InvalidArgumentError("names: one per recording");
  if (options.bootstrap_replicates < 0 || options.bootstrap_replicates > 10'000) {
    return absl::InvalidArgumentError(
        absl::StrCat("bootstrap_replicates: must be in [0, 10000], got ", options.bootstrap_replicates));
  }
  for (const std::string& entry : options.keep) {
    const std::string field = entry.substr(entry.find(':') == std::string::npos ? 0 : entry.find(':') + 1);
    bool known = false;
    for (const char* f : kTunableFields) known = known || field == f;
    if (!known) {
      return absl::InvalidArgumentError(absl::StrCat("keep: '", entry, "' is not one of ",
                                                     absl::StrJoin(kTunableFields, ", "),
                                                     " (optionally prefixed 'detector_name:')"));
    }
  }
  for (const auto* sizes : {&options.design_step, &options.design_ramp_per_s}) {
    for (const auto& [name, size] : *sizes) {
      if (!std::isfinite(size) || size <= 0.0) {
        return absl::InvalidArgumentError(absl::StrCat(
            sizes == &options.design_step ? "design_step" : "design_ramp_per_s", ": must be > 0 and finite, got ", size,
            name.empty() ? "" : " for '", name, name.empty() ? "" : "'"));
      }
    }
  }
  TuneResult result;
  result.target_false_alarms_per_hour = options.target_false_alarms_per_hour;
  result.sample_rate_hz = base.sample_rate_hz;
  for (size_t d = 0; d < base.detectors.size(); ++d) {
    result.detectors.push_back(TuneDetector(base, static_cast<int>(d), recordings, names, options));
  }
  return result;
}

}  // namespace hotfire::tune
