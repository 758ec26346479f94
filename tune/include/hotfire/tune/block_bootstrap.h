// The moving-block bootstrap (Kuensch 1989, Ann. Statist. 17, 1217-1241): a resample of a
// stationary series made of blocks of `block` consecutive values starting at uniformly drawn
// positions, concatenated and cut to the original length. Within a block the autocorrelation is
// kept; at the joins it is broken, so a block several times longer than the correlation length
// (the Bartlett bandwidth of run_length.h) keeps the lag-j autocorrelations up to about
// rho_j (1 - j / block).
//
// The tune library resamples a detector's armed, available residuals and replays delta + CUSUM
// on each resample to estimate the false-alarm rate with an uncertainty. Residuals of a real run
// are not stationary: their spread may drift over an hour (the simulator's EKF residual grows from
// 800 to 2300 Pa), which the adaptive delta follows, but a block join would put a wide block right
// after a narrow one, a jump in spread that no run has, and raise alarms there (509 per hour where
// the data had none). So LocallyScaledResample resamples the locally standardised residual
// z = (r - m(t)) / s(t) and puts each resampled value back on the destination's m(t) and s(t):
// the blocks keep their autocorrelation, the resample keeps the data's slow change of level and
// spread. Block length: max(ceil(n^(1/3)), 4 (L + 1), 2 theta) samples, L the Bartlett bandwidth;
// local window: max(20 theta, 10 s) (tuner.cc).
//
// Deterministic for a seed (std::mt19937_64). Pure functions; thread-compatible.
#ifndef HOTFIRE_TUNE_BLOCK_BOOTSTRAP_H_
#define HOTFIRE_TUNE_BLOCK_BOOTSTRAP_H_

#include <cstdint>
#include <random>
#include <span>
#include <vector>

namespace hotfire::tune {

// One resample of `values` (size n >= 1) with blocks of min(block, n) values (block >= 1),
// written to *out (resized to n). Block starts are uniform on [0, n - block].
void MovingBlockResample(std::span<const double> values, int64_t block, std::mt19937_64& rng, std::vector<double>* out);

// Centred moving mean and population standard deviation over `window` samples (window >= 1;
// truncated at the ends).
struct LocalScale {
  std::vector<double> mean;
  std::vector<double> std;
};
LocalScale LocalMeanStd(std::span<const double> values, int64_t window);

// out[t] = scale.mean[t] + scale.std[t] * z*[t], z* a moving-block resample (blocks of `block`) of
// z = (values - scale.mean) / scale.std (0 where std is 0). `scale` must be LocalMeanStd(values, .).
void LocallyScaledResample(std::span<const double> values, const LocalScale& scale, int64_t block, std::mt19937_64& rng,
                           std::vector<double>* out);

}  // namespace hotfire::tune

#endif  // HOTFIRE_TUNE_BLOCK_BOOTSTRAP_H_
