// Trend compensation of a rolling-mean reference (DetectorConfig::trend_samples, docs/tuning.md
// "Slow drifts: the trend"): what a reference of the W preceding samples gets wrong while the
// circuit drifts slowly (the walls' heat soak moves the flow coefficient c by about 1 % in the
// first 20 s of a firing, docs/simulator.md).
//
// Under a drift of slope s per sample the mean of the W preceding samples lags the signal by
// s (W + 1) / 2, so the residual x - reference carries a bias m = s (W + 1) / 2 for as long as the
// drift lasts. That bias eats into the CUSUM's margin (Eq. 7: the sums drift up by m per sample
// on top of the noise) and makes a natural drift look like a small fault; on the generality
// grid's small, hot circuit it raised most of the false alarms (docs/generality.md). This class
// estimates m as the mean of the residual over the samples in which the reference learned (an
// average weighted 1/k over the first samples after each arming, then exponential with horizon
// `trend_samples`) and returns
//     r' = r - m.
// m does not learn while the detector holds a fault (the reference does not learn either), so a
// persistent fault stays in r' whole; a fault's onset before its hold engages reaches m with
// weight 1 / trend_samples per sample, which is why the horizon must be long against a fault's
// build-up (5 s on the water circuit; 2 s lost faults, docs/tuning.md).
// Not done, measured and rejected: extrapolating the frozen reference along s = m / lag while a
// hold lasts. The slope's error is multiplied by (held samples) / lag, and on the grid that ate the
// faults it was meant to keep (leak F1 0.85 -> 0.55).
//
// Units: those of the residual. Value type, not thread-safe; Adjust never allocates or fails.
#ifndef HOTFIRE_REFERENCE_TREND_H_
#define HOTFIRE_REFERENCE_TREND_H_

#include <cstdint>

#include "absl/status/statusor.h"

namespace hotfire {

class ReferenceTrend {
 public:
  static constexpr int64_t kMaxTrendSamples = 100'000'000;

  // trend_samples in [1, kMaxTrendSamples]: the horizon of the bias estimate. The message is
  // relative to the field that set it.
  static absl::StatusOr<ReferenceTrend> Create(int64_t trend_samples);

  // `residual`: r = x - reference of this sample (finite); `learned`: whether the reference took
  // this sample in (false while the detector holds a fault). Returns r - m with m as before this
  // sample, then, if `learned`, takes r into m.
  double Adjust(double residual, bool learned) {
    const double adjusted = residual - bias_;
    if (learned) {
      if (count_ < trend_samples_) ++count_;
      bias_ += (residual - bias_) / static_cast<double>(count_);
    }
    return adjusted;
  }

  // After arming: the estimate starts again (a new operating point drifts at its own rate); the
  // first sample then sets m.
  void Restart() { count_ = 0; }

  double bias() const { return bias_; }  // m, in the residual's unit

 private:
  explicit ReferenceTrend(int64_t trend_samples) : trend_samples_(trend_samples) {}

  int64_t trend_samples_;
  int64_t count_ = 0;   // learned samples since the last Restart, capped at trend_samples_
  double bias_ = 0.0;   // m
};

}  // namespace hotfire

#endif  // HOTFIRE_REFERENCE_TREND_H_
