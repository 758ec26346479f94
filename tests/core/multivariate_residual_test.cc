// MultivariateResidual against an independent numpy implementation of docs/multivariate.md
// (tests/core/multivariate_reference.py, run under /usr/bin/python3), sample by sample, and
// against cases computed by hand: exact collinearity, exactly rank-1 data, the frozen update,
// non-finite input, the validation messages and the no-allocation promise of Step.
#include "hotfire/multivariate_residual.h"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <ostream>
#include <random>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "hotfire/run_channels.h"

// Step's promise of no allocation, checked by counting every malloc of the process while a flag
// is set: libstdc++'s operator new and Eigen's aligned_malloc both end in these. Not under the
// sanitizers, which own malloc themselves, and only on glibc, which exports __libc_malloc.
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer) || __has_feature(thread_sanitizer)
#define HOTFIRE_SANITIZED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define HOTFIRE_SANITIZED 1
#endif
#if defined(__GLIBC__) && !defined(HOTFIRE_SANITIZED)
#define HOTFIRE_COUNT_ALLOCATIONS 1
namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void Count() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);
void* malloc(size_t n) {
  Count();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t size) {
  Count();
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t n) {
  Count();
  return __libc_realloc(p, n);
}
void* aligned_alloc(size_t alignment, size_t n) {
  Count();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, size_t alignment, size_t n) {
  Count();
  *out = __libc_memalign(alignment, n);
  return *out == nullptr ? 12 /* ENOMEM */ : 0;
}
void free(void* p) { __libc_free(p); }
}
#endif

namespace hotfire {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr const char* kField = "detectors[2].multivariate";

RunChannels Channels(const std::vector<std::string>& names) {
  RunConfig config;
  for (const std::string& name : names) config.channels.push_back({name, "1", false, ChannelRole::kOther});
  absl::StatusOr<RunChannels> channels = RunChannels::Create(config);
  EXPECT_TRUE(channels.ok()) << channels.status();
  return *std::move(channels);
}

std::vector<std::string> Names(int p) {
  std::vector<std::string> names;
  for (int i = 0; i < p; ++i) names.push_back(absl::StrCat("c", i));
  return names;
}

MultivariateResidualConfig Config(MultivariateMethod method, const std::vector<std::string>& channels,
                                  std::string target, int64_t calibration) {
  MultivariateResidualConfig config;
  config.channels = channels;
  config.method = method;
  config.target = std::move(target);
  config.calibration_samples = calibration;
  return config;
}

MultivariateResidual Make(const MultivariateResidualConfig& config, const RunChannels& channels) {
  absl::StatusOr<MultivariateResidual> residual = MultivariateResidual::Create(config, channels, kField);
  EXPECT_TRUE(residual.ok()) << residual.status();
  return *std::move(residual);
}

ResidualSample Step(MultivariateResidual& residual, std::span<const double> row, bool learn = true) {
  return residual.Step(SampleView{0, 1e-3, row, {}}, learn);
}

// ---------------------------------------------------------------------------------------------
// Against numpy.

// Seeded correlated data: p channels driven by two latent factors plus noise of a different level
// per channel (so no two discarded eigenvalues tie), about offsets as unlike as 3e5 Pa and 2 kg/s.
// After calibration the operating point moves along the model (the factors' mean shifts), channel
// c1 takes a step off it, learning stops for a while, and some samples are NaN or infinite.
struct Dataset {
  std::vector<std::string> names;
  int p = 0;
  int n = 0;
  std::vector<double> values;  // n x p, row-major
  std::vector<char> learn;
  std::span<const double> row(int t) const { return {values.data() + static_cast<size_t>(t) * p, static_cast<size_t>(p)}; }
};

Dataset Correlated(uint64_t seed, int p, int n, int calibration_end) {
  Dataset data;
  data.names = Names(p);
  data.p = p;
  data.n = n;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> offset(p), scale(p), noise(p), l0(p), l1(p);
  for (int i = 0; i < p; ++i) {
    offset[i] = (i % 3 == 0 ? 3e5 : i % 3 == 1 ? 2.0 : 50.0) * (1.0 + 0.1 * i);
    scale[i] = offset[i] * 1e-2;
    noise[i] = 0.05 + 0.3 * (i + 1) / p;
    l0[i] = normal(rng);
    l1[i] = normal(rng);
  }
  for (int t = 0; t < n; ++t) {
    double s0 = normal(rng), s1 = normal(rng);
    if (t > calibration_end + 1000) s0 += 0.8;  // a new operating point along the model
    for (int i = 0; i < p; ++i) {
      double x = offset[i] + scale[i] * (l0[i] * s0 + l1[i] * s1 + noise[i] * normal(rng));
      if (i == 1 && t >= calibration_end + 2000 && t < calibration_end + 2500) x += 3.0 * scale[i] * noise[i];
      data.values.push_back(x);
    }
    data.learn.push_back(!(t >= calibration_end + 2000 && t < calibration_end + 2600));
  }
  for (int t : {5, 300, calibration_end + 500, calibration_end + 2100}) {
    if (t < n) data.values[t * p + t % p] = kNaN;
  }
  if (calibration_end + 700 < n) data.values[(calibration_end + 700) * p + 1] = kInf;
  return data;
}

std::string TempPath(const std::string& name) {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string test = absl::StrCat(info->test_suite_name(), "_", info->name());
  for (char& c : test) {
    if (c == '/') c = '_';
  }
  return absl::StrCat(::testing::TempDir(), "/", test, "_", name);
}

std::string Exact(double v) {  // 17 significant digits: the double round-trips
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

struct ReferenceRow {
  int fault = 0;
  int available = 0;
  double residual = kNaN, estimate = kNaN, nis = kNaN;
};

// Writes `data`, runs the numpy reference with `config`, reads its rows back.
std::vector<ReferenceRow> RunReference(const Dataset& data, const MultivariateResidualConfig& config) {
  const std::string input = TempPath("input.csv");
  const std::string output = TempPath("output.csv");
  {
    std::FILE* f = std::fopen(input.c_str(), "w");
    EXPECT_NE(f, nullptr);
    std::fprintf(f, "learn");
    for (const std::string& name : data.names) std::fprintf(f, ",%s", name.c_str());
    std::fprintf(f, "\n");
    for (int t = 0; t < data.n; ++t) {
      std::fprintf(f, "%d", data.learn[t] ? 1 : 0);
      for (double v : data.row(t)) std::fprintf(f, ",%.17g", v);
      std::fprintf(f, "\n");
    }
    std::fclose(f);
  }
  const std::string command = absl::StrCat(
      "/usr/bin/python3 ", HOTFIRE_SOURCE_DIR, "/tests/core/multivariate_reference.py --input ", input,
      " --output ", output, " --method ", config.method == MultivariateMethod::kRegression ? "regression" : "pca_spe",
      config.target.empty() ? "" : " --target ", config.target, " --calibration_samples ", config.calibration_samples,
      " --calibration_skip_samples ", config.calibration_skip_samples, " --ridge ", Exact(config.ridge),
      " --variance_fraction ", Exact(config.variance_fraction), " --update_forgetting_factor ",
      Exact(config.update_forgetting_factor), " --refit_every ", MultivariateResidual::kRefitEvery);
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  std::vector<ReferenceRow> rows;
  std::ifstream in(output);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    ReferenceRow row;
    std::istringstream fields(line);
    std::string field;
    std::getline(fields, field, ',');
    row.fault = std::atoi(field.c_str());
    std::getline(fields, field, ',');
    row.available = std::atoi(field.c_str());
    double* out[] = {&row.residual, &row.estimate, &row.nis};
    for (double* v : out) {
      std::getline(fields, field, ',');
      *v = std::strtod(field.c_str(), nullptr);
    }
    rows.push_back(row);
  }
  std::remove(input.c_str());
  std::remove(output.c_str());
  return rows;
}

struct ReferenceCase {
  MultivariateMethod method;
  int p;
  double forgetting;
  uint64_t seed;
};

std::ostream& operator<<(std::ostream& os, const ReferenceCase& c) {
  return os << (c.method == MultivariateMethod::kRegression ? "regression" : "pca_spe") << "_p" << c.p << "_f"
            << c.forgetting << "_seed" << c.seed;
}

class MultivariateReferenceTest : public ::testing::TestWithParam<ReferenceCase> {};

// Both sides agree within 1e-9 of (|reference| + the column's RMS): relative, with the column's
// scale standing in where a residual crosses zero.
void ExpectColumnNear(const std::vector<double>& ours, const std::vector<double>& reference, const char* what) {
  double sum_squares = 0.0;
  for (double v : reference) sum_squares += v * v;
  const double rms = std::sqrt(sum_squares / reference.size());
  int mismatches = 0;
  for (size_t i = 0; i < ours.size(); ++i) {
    const double tolerance = 1e-9 * (std::abs(reference[i]) + rms);
    if (!(std::abs(ours[i] - reference[i]) <= tolerance) && ++mismatches <= 5) {
      ADD_FAILURE() << what << " at valid sample " << i << ": " << ours[i] << " vs numpy " << reference[i];
    }
  }
  EXPECT_EQ(mismatches, 0) << what;
}

TEST_P(MultivariateReferenceTest, MatchesNumpySampleBySample) {
  const ReferenceCase c = GetParam();
  constexpr int kSkip = 20, kCalibration = 1500, kSamples = 5000;
  const Dataset data = Correlated(c.seed, c.p, kSamples, kSkip + kCalibration);
  MultivariateResidualConfig config =
      Config(c.method, data.names, c.method == MultivariateMethod::kRegression ? "c1" : "", kCalibration);
  config.calibration_skip_samples = kSkip;
  config.ridge = 1e-3;
  config.variance_fraction = 0.9;
  config.update_forgetting_factor = c.forgetting;
  const std::vector<ReferenceRow> reference = RunReference(data, config);
  ASSERT_EQ(static_cast<int>(reference.size()), data.n);

  MultivariateResidual residual = Make(config, Channels(data.names));
  std::vector<double> ours_r, ours_e, ours_n, ref_r, ref_e, ref_n;
  for (int t = 0; t < data.n; ++t) {
    const ResidualSample out = Step(residual, data.row(t), data.learn[t]);
    ASSERT_EQ(out.fault == InputFault::kNotFinite, reference[t].fault == 1) << "sample " << t;
    ASSERT_EQ(out.available, reference[t].available == 1) << "sample " << t;
    if (!out.available) continue;
    ours_r.push_back(out.residual);
    ours_e.push_back(out.estimate);
    ref_r.push_back(reference[t].residual);
    ref_e.push_back(reference[t].estimate);
    if (c.method == MultivariateMethod::kPcaSpe) {
      ours_n.push_back(out.nis);
      ref_n.push_back(reference[t].nis);
    } else {
      EXPECT_TRUE(std::isnan(out.nis));
    }
  }
  ASSERT_GT(ours_r.size(), 3000u);
  if (c.method == MultivariateMethod::kPcaSpe) {
    EXPECT_EQ(residual.components(), 2);  // the data's two latent factors
  }
  ExpectColumnNear(ours_r, ref_r, "residual");
  ExpectColumnNear(ours_e, ref_e, c.method == MultivariateMethod::kRegression ? "prediction" : "SPE");
  ExpectColumnNear(ours_n, ref_n, "Hotelling T2");
}

INSTANTIATE_TEST_SUITE_P(
    SeedsSizesAndUpdates, MultivariateReferenceTest,
    ::testing::Values(ReferenceCase{MultivariateMethod::kRegression, 2, 1.0, 1},
                      ReferenceCase{MultivariateMethod::kRegression, 4, 1.0, 2},
                      ReferenceCase{MultivariateMethod::kRegression, 6, 0.995, 3},
                      ReferenceCase{MultivariateMethod::kRegression, 16, 0.99, 4},
                      ReferenceCase{MultivariateMethod::kPcaSpe, 3, 1.0, 5},
                      ReferenceCase{MultivariateMethod::kPcaSpe, 5, 1.0, 6},
                      ReferenceCase{MultivariateMethod::kPcaSpe, 8, 0.995, 7},
                      ReferenceCase{MultivariateMethod::kPcaSpe, 16, 0.999, 8}));

// ---------------------------------------------------------------------------------------------
// By hand.

// x at 10 spread values, y = 2 x + 1 exactly: the calibration of both hand cases.
const std::vector<double> kLineX = {-3.0, 0.5, 1.0, 2.25, 4.0, 5.5, 7.0, 8.0, 9.5, 12.0};

// Population standard deviation of kLineX, two-pass.
double LineStdX() {
  double mean = 0.0;
  for (double x : kLineX) mean += x;
  mean /= kLineX.size();
  double ss = 0.0;
  for (double x : kLineX) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / kLineX.size());
}

double LineMeanX() {
  double mean = 0.0;
  for (double x : kLineX) mean += x;
  return mean / kLineX.size();
}

TEST(MultivariateResidualTest, RegressionOnExactlyCollinearDataIsZeroOnTheLineAndTheStepOffIt) {
  MultivariateResidualConfig config =
      Config(MultivariateMethod::kRegression, {"x", "y"}, "y", static_cast<int64_t>(kLineX.size()));
  config.ridge = 0.0;
  MultivariateResidual residual = Make(config, Channels({"x", "y"}));
  for (double x : kLineX) {
    const double row[] = {x, 2.0 * x + 1.0};
    EXPECT_FALSE(Step(residual, row).available);
  }
  ASSERT_TRUE(residual.calibrated());
  for (double x : kLineX) {  // the calibration data again: explained exactly
    const double row[] = {x, 2.0 * x + 1.0};
    const ResidualSample out = Step(residual, row);
    ASSERT_TRUE(out.available);
    EXPECT_NEAR(out.residual, 0.0, 1e-13);
    EXPECT_NEAR(out.estimate, 2.0 * x + 1.0, 1e-13);
  }
  constexpr double kDelta = 0.37;
  for (double x : {-10.0, 3.0, 50.0}) {  // a step in y, also away from the calibration range
    const double row[] = {x, 2.0 * x + 1.0 + kDelta};
    const ResidualSample out = Step(residual, row);
    EXPECT_NEAR(out.residual, kDelta, 1e-12);
    EXPECT_NEAR(out.estimate, 2.0 * x + 1.0, 1e-12);
  }
  EXPECT_EQ(residual.flag_names().s1, "y_above_model");
  EXPECT_EQ(residual.flag_names().s2, "y_below_model");
}

TEST(MultivariateResidualTest, PcaOnRankOneDataHasZeroSpeOnTheLineAndTheSquaredDistanceOffIt) {
  MultivariateResidualConfig config =
      Config(MultivariateMethod::kPcaSpe, {"x", "y"}, "", static_cast<int64_t>(kLineX.size()));
  MultivariateResidual residual = Make(config, Channels({"x", "y"}));
  for (double x : kLineX) {
    const double row[] = {x, 2.0 * x + 1.0};
    Step(residual, row);
  }
  ASSERT_EQ(residual.components(), 1);
  const double mu_x = LineMeanX(), sd_x = LineStdX(), sd_y = 2.0 * sd_x;
  for (double x : {-4.0, 0.0, 6.0, 20.0}) {
    const double row[] = {x, 2.0 * x + 1.0};
    const ResidualSample out = Step(residual, row);
    const double a = (x - mu_x) / sd_x;  // z = (a, a): on the line, score sqrt(2) a, lambda_1 = 2
    EXPECT_NEAR(out.estimate, 0.0, 1e-20 + 1e-26 * a * a);
    EXPECT_NEAR(out.residual, 0.0, 1e-13);  // SPE_0 = the discarded eigenvalue, 0
    EXPECT_NEAR(out.nis, a * a, 1e-9 * (a * a + 1.0));
  }
  for (double delta : {0.5, -2.0}) {
    const double x = 3.0;
    const double row[] = {x, 2.0 * x + 1.0 + delta};
    const ResidualSample out = Step(residual, row);
    // z - (its projection on (1, 1)/sqrt 2) = (delta / sd_y) (-1, 1) / 2: squared, (delta/sd_y)^2/2.
    const double expected = (delta / sd_y) * (delta / sd_y) / 2.0;
    EXPECT_NEAR(out.estimate, expected, 1e-9 * expected);
    EXPECT_NEAR(out.residual, expected, 1e-9 * expected);
  }
  EXPECT_EQ(residual.flag_names().s1, "off_model_subspace");
  EXPECT_EQ(residual.flag_names().s2, "below_calibration_spe");
}

// Two channels y = 2 x + 1 + noise, seeded.
std::vector<std::vector<double>> NoisyLine(uint64_t seed, int n, double y_offset) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<std::vector<double>> rows;
  for (int i = 0; i < n; ++i) {
    const double x = 5.0 + normal(rng);
    rows.push_back({x, 2.0 * x + 1.0 + y_offset + 0.1 * normal(rng)});
  }
  return rows;
}

TEST(MultivariateResidualTest, LearnFalseFreezesTheUpdate) {
  MultivariateResidualConfig config = Config(MultivariateMethod::kRegression, {"x", "y"}, "y", 200);
  config.update_forgetting_factor = 0.9;
  MultivariateResidualConfig frozen_config = config;
  frozen_config.update_forgetting_factor = 1.0;
  const RunChannels channels = Channels({"x", "y"});
  MultivariateResidual held = Make(config, channels);
  MultivariateResidual frozen = Make(frozen_config, channels);
  for (const auto& row : NoisyLine(1, 200, 0.0)) {
    Step(held, row);
    Step(frozen, row);
  }
  const std::vector<std::vector<double>> moved = NoisyLine(2, 1000, 3.0);
  for (int i = 0; i < 500; ++i) {  // held: exactly the frozen model, bit for bit
    const ResidualSample a = Step(held, moved[i], /*learn=*/false);
    const ResidualSample b = Step(frozen, moved[i]);
    ASSERT_EQ(a.residual, b.residual) << i;
    ASSERT_EQ(a.estimate, b.estimate) << i;
  }
  double last = 0.0;
  for (int i = 500; i < 1000; ++i) last = Step(held, moved[i], /*learn=*/true).residual;
  EXPECT_LT(std::abs(last), 0.5);  // learned the new operating point (3.0 at first)
}

TEST(MultivariateResidualTest, UpdateMovesTheModelToANewOperatingPointAtEachRefit) {
  MultivariateResidualConfig config = Config(MultivariateMethod::kRegression, {"x", "y"}, "y", 500);
  config.update_forgetting_factor = 0.99;
  MultivariateResidual residual = Make(config, Channels({"x", "y"}));
  for (const auto& row : NoisyLine(3, 500, 0.0)) Step(residual, row);
  // A constant sample at a new operating point, y 3.0 above the calibration's line: the model is
  // unchanged for kRefitEvery samples, then refitted with a mean moved toward it.
  const double row[] = {5.0, 11.0 + 3.0};
  const double first = Step(residual, row).residual;
  EXPECT_NEAR(first, 3.0, 0.1);
  for (int i = 1; i < MultivariateResidual::kRefitEvery; ++i) ASSERT_EQ(Step(residual, row).residual, first) << i;
  double previous = first;
  for (int refit = 0; refit < 10; ++refit) {
    const double now = Step(residual, row).residual;
    EXPECT_LT(std::abs(now), std::abs(previous));  // each refit moves the prediction toward the sample
    for (int i = 1; i < MultivariateResidual::kRefitEvery; ++i) Step(residual, row);
    previous = now;
  }
  // After 900 updates mu has moved all but 0.99^900 = 1.2e-4 of the way: the residual is about 0.
  EXPECT_LT(std::abs(previous), 0.01);
}

TEST(MultivariateResidualTest, NonFiniteInputIsAFaultAndHoldsTheState) {
  for (MultivariateMethod method : {MultivariateMethod::kRegression, MultivariateMethod::kPcaSpe}) {
    MultivariateResidualConfig config =
        Config(method, {"x", "y", "z"}, method == MultivariateMethod::kRegression ? "z" : "", 100);
    config.calibration_skip_samples = 10;
    config.update_forgetting_factor = 0.95;
    const RunChannels channels = Channels({"x", "y", "z"});
    MultivariateResidual faulted = Make(config, channels);
    MultivariateResidual clean = Make(config, channels);
    std::mt19937_64 rng(7);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (int t = 0; t < 600; ++t) {
      if (t % 37 == 3) {  // during the skip, the calibration and the update
        const double bad[] = {1.0, t % 2 ? kNaN : -kInf, 2.0};
        const ResidualSample out = Step(faulted, bad);
        EXPECT_EQ(out.fault, InputFault::kNotFinite);
        EXPECT_FALSE(out.available);
        EXPECT_TRUE(std::isnan(out.residual));
      }
      const double a = normal(rng), b = normal(rng);
      const double row[] = {a, a + b, 3.0 * a - b + 0.2 * normal(rng)};
      const ResidualSample x = Step(faulted, row);
      const ResidualSample y = Step(clean, row);
      ASSERT_EQ(x.available, y.available) << t;
      ASSERT_EQ(x.fault, InputFault::kNone);
      if (x.available) {
        ASSERT_EQ(x.residual, y.residual) << t;
        ASSERT_EQ(x.estimate, y.estimate) << t;
      }
    }
    EXPECT_TRUE(faulted.calibrated());
  }
}

TEST(MultivariateResidualTest, ChannelConstantDuringCalibrationGetsTheStdFloor) {
  MultivariateResidualConfig config = Config(MultivariateMethod::kPcaSpe, {"x", "y", "k"}, "", 50);
  MultivariateResidual pca = Make(config, Channels({"x", "y", "k"}));
  config.method = MultivariateMethod::kRegression;
  config.target = "y";
  MultivariateResidual regression = Make(config, Channels({"x", "y", "k"}));
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int t = 0; t < 50; ++t) {
    const double x = normal(rng);
    const double row[] = {x, x + 0.1 * normal(rng), 7.0};
    Step(pca, row);
    Step(regression, row);
  }
  const double still[] = {0.3, 0.3, 7.0};
  const ResidualSample pca_still = Step(pca, still);
  const ResidualSample regression_still = Step(regression, still);
  EXPECT_TRUE(std::isfinite(pca_still.residual));
  EXPECT_LT(pca_still.estimate, 10.0);
  EXPECT_TRUE(std::isfinite(regression_still.residual));
  // k moves by 1e-6 after a calibration in which it never moved: sigma_k = 1e-12 (7 + 1) = 8e-12, a z of 125,000.
  const double moved[] = {0.3, 0.3, 7.0 + 1e-6};
  EXPECT_GT(Step(pca, moved).estimate, 1e9);
  EXPECT_EQ(Step(regression, moved).residual, regression_still.residual);  // k gets weight 0
}

TEST(MultivariateResidualTest, StepNeverAllocates) {
#if !defined(HOTFIRE_COUNT_ALLOCATIONS)
  GTEST_SKIP() << "allocations are counted only on glibc without sanitizers";
#else
  const std::vector<std::string> names = Names(MultivariateResidual::kMaxChannels);
  const Dataset data = Correlated(21, MultivariateResidual::kMaxChannels, 1500, 300);
  const RunChannels channels = Channels(names);
  for (MultivariateMethod method : {MultivariateMethod::kRegression, MultivariateMethod::kPcaSpe}) {
    MultivariateResidualConfig config =
        Config(method, names, method == MultivariateMethod::kRegression ? "c3" : "", 300);
    config.update_forgetting_factor = 0.99;  // refits every kRefitEvery samples, on the path too
    MultivariateResidual residual = Make(config, channels);
    std::vector<ResidualSample> outputs(data.n);
    g_allocations = 0;
    g_counting = true;
    for (int t = 0; t < data.n; ++t) outputs[t] = Step(residual, data.row(t));
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0);
    EXPECT_TRUE(outputs.back().available);
  }
#endif
}

// ---------------------------------------------------------------------------------------------
// Validation: the whole message, naming the field.

std::string CreateError(const MultivariateResidualConfig& config) {
  absl::StatusOr<MultivariateResidual> residual =
      MultivariateResidual::Create(config, Channels({"p_in", "p_out", "q", "v"}), kField);
  EXPECT_EQ(residual.status().code(), absl::StatusCode::kInvalidArgument);
  return std::string(residual.status().message());
}

TEST(MultivariateResidualTest, RejectsInvalidConfigurationsNamingTheField) {
  const MultivariateResidualConfig good = Config(MultivariateMethod::kRegression, {"p_in", "q"}, "q", 100);
  EXPECT_TRUE(MultivariateResidual::Create(good, Channels({"p_in", "p_out", "q", "v"}), kField).ok());
  auto with = [&](auto change) {
    MultivariateResidualConfig config = good;
    change(config);
    return CreateError(config);
  };
  EXPECT_EQ(with([](auto& c) { c.channels = {"q"}; }),
            "detectors[2].multivariate.channels: must name 2 to 16 channels, got 1");
  EXPECT_EQ(with([](auto& c) { c.channels = std::vector<std::string>(17, "q"); }),
            "detectors[2].multivariate.channels: must name 2 to 16 channels, got 17");
  EXPECT_EQ(with([](auto& c) { c.channels = {"p_in", "q2"}; }),
            "detectors[2].multivariate.channels[1]: no channel named 'q2' (channels: p_in, p_out, q, v)");
  EXPECT_EQ(with([](auto& c) { c.channels = {"p_in", "q", "p_in"}; }),
            "detectors[2].multivariate.channels[2]: channel 'p_in' is already channels[0]");
  EXPECT_EQ(with([](auto& c) { c.target = ""; }),
            "detectors[2].multivariate.target: a target channel is required for method regression");
  EXPECT_EQ(with([](auto& c) { c.target = "v"; }),
            "detectors[2].multivariate.target: 'v' is not one of the model's channels (p_in, q)");
  EXPECT_EQ(with([](auto& c) { c.method = MultivariateMethod::kPcaSpe; }),
            "detectors[2].multivariate.target: must be empty for method pca_spe (it predicts no single "
            "channel), got 'q'");
  EXPECT_EQ(with([](auto& c) { c.method = static_cast<MultivariateMethod>(7); }),
            "detectors[2].multivariate.method: unknown method 7");
  EXPECT_EQ(with([](auto& c) { c.calibration_samples = 2; }),
            "detectors[2].multivariate.calibration_samples: must be in [3, 10000000] (channels + 1 at least), "
            "got 2");
  EXPECT_EQ(with([](auto& c) { c.calibration_samples = 10'000'001; }),
            "detectors[2].multivariate.calibration_samples: must be in [3, 10000000] (channels + 1 at least), "
            "got 10000001");
  EXPECT_EQ(with([](auto& c) { c.calibration_skip_samples = -1; }),
            "detectors[2].multivariate.calibration_skip_samples: must be >= 0, got -1");
  EXPECT_EQ(with([](auto& c) { c.ridge = -0.5; }), "detectors[2].multivariate.ridge: must be >= 0 and finite, got -0.5");
  EXPECT_EQ(with([](auto& c) { c.ridge = kInf; }), "detectors[2].multivariate.ridge: must be >= 0 and finite, got inf");
  EXPECT_EQ(with([](auto& c) { c.variance_fraction = 1.0; }),
            "detectors[2].multivariate.variance_fraction: must be in (0, 1), got 1");
  EXPECT_EQ(with([](auto& c) { c.variance_fraction = kNaN; }),
            "detectors[2].multivariate.variance_fraction: must be in (0, 1), got nan");
  EXPECT_EQ(with([](auto& c) { c.update_forgetting_factor = 0.0; }),
            "detectors[2].multivariate.update_forgetting_factor: must be in (0, 1], got 0");
  EXPECT_EQ(with([](auto& c) { c.update_forgetting_factor = 1.5; }),
            "detectors[2].multivariate.update_forgetting_factor: must be in (0, 1], got 1.5");
}

}  // namespace
}  // namespace hotfire
