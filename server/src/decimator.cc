#include "decimator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "hotfire/formats/outputs_proto.h"

namespace hotfire::server {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Far beyond any run, and small enough that index * L never overflows.
constexpr int64_t kMaxBucketSamples = int64_t{1} << 40;

// How far a state is from monitoring (documented order).
int StateRank(DetectorState state) {
  switch (state) {
    case DetectorState::kMonitoring: return 0;
    case DetectorState::kCalibrating: return 1;
    case DetectorState::kWarmingUp: return 2;
    case DetectorState::kDisarmed: return 3;
    case DetectorState::kInputInvalid: return 4;
  }
  return 4;
}

DetectorState StateOfRank(int rank) {
  switch (rank) {
    case 0: return DetectorState::kMonitoring;
    case 1: return DetectorState::kCalibrating;
    case 2: return DetectorState::kWarmingUp;
    case 3: return DetectorState::kDisarmed;
    default: return DetectorState::kInputInvalid;
  }
}

void Widen(double v, double* lo, double* hi) {
  if (std::isnan(v)) return;
  if (std::isnan(*lo) || v < *lo) *lo = v;
  if (std::isnan(*hi) || v > *hi) *hi = v;
}

}  // namespace

int64_t BucketSamples(double sample_rate_hz, double points_per_second) {
  if (!(points_per_second > 0) || !(sample_rate_hz > 0)) return 1;
  const double ratio = std::ceil(sample_rate_hz / points_per_second);
  if (!(ratio < static_cast<double>(kMaxBucketSamples))) return kMaxBucketSamples;
  return ratio < 1 ? 1 : static_cast<int64_t>(ratio);
}

Decimator::Decimator(int64_t bucket_samples, int detectors, int channels, bool include_inputs,
                     int32_t max_buckets_per_message)
    : bucket_samples_(bucket_samples < 1 ? 1 : bucket_samples),
      detectors_(detectors),
      channels_(include_inputs ? channels : 0),
      include_inputs_(include_inputs),
      max_buckets_per_message_(max_buckets_per_message),
      min_(detectors * kSeriesPerDetector + channels_, kNaN),
      max_(detectors * kSeriesPerDetector + channels_, kNaN),
      flags_(detectors, 0),
      worst_(detectors, 0) {}

void Decimator::Add(int64_t sequence, int64_t t_ns, std::span<const DetectorOutput> row,
                    std::span<const double> inputs) {
  const int64_t index = sequence / bucket_samples_;
  if (open_ && index != index_) CloseOpen();
  if (!open_) {
    open_ = true;
    index_ = index;
    first_sequence_ = sequence;
    t_start_ns_ = t_ns;
    samples_ = 0;
    std::fill(min_.begin(), min_.end(), kNaN);
    std::fill(max_.begin(), max_.end(), kNaN);
    std::fill(flags_.begin(), flags_.end(), 0u);
    std::fill(worst_.begin(), worst_.end(), 0);
  }
  t_end_ns_ = t_ns;
  ++samples_;
  for (int d = 0; d < detectors_; ++d) {
    const DetectorOutput& o = row[d];
    const int base = d * kSeriesPerDetector;
    Widen(o.residual, &min_[base + kResidual], &max_[base + kResidual]);
    Widen(o.delta, &min_[base + kDelta], &max_[base + kDelta]);
    Widen(o.s1, &min_[base + kS1], &max_[base + kS1]);
    Widen(o.s2, &min_[base + kS2], &max_[base + kS2]);
    flags_[d] |= formats::FlagBits(o);
    worst_[d] = std::max(worst_[d], StateRank(o.state));
  }
  if (include_inputs_) {
    const int base = detectors_ * kSeriesPerDetector;
    for (int c = 0; c < channels_; ++c) Widen(inputs[c], &min_[base + c], &max_[base + c]);
  }
}

void Decimator::CloseIfComplete(int64_t next_sequence) {
  if (open_ && next_sequence >= (index_ + 1) * bucket_samples_) CloseOpen();
}

void Decimator::Flush() {
  if (open_) CloseOpen();
}

void Decimator::CloseOpen() {
  open_ = false;
  if (ready_.empty() ||
      (max_buckets_per_message_ > 0 && ready_.back().samples_size() >= max_buckets_per_message_)) {
    ready_.emplace_back();
    v1::DecimatedOutputs& message = ready_.back();
    message.set_first_sequence(first_sequence_);
    for (int d = 0; d < detectors_; ++d) message.add_detectors();
    for (int c = 0; c < channels_; ++c) message.add_inputs();
  }
  v1::DecimatedOutputs& message = ready_.back();
  message.add_t_start_ns(t_start_ns_);
  message.add_t_end_ns(t_end_ns_);
  message.add_samples(samples_);
  for (int d = 0; d < detectors_; ++d) {
    v1::DecimatedDetector& detector = *message.mutable_detectors(d);
    const int base = d * kSeriesPerDetector;
    v1::Envelope* envelopes[kSeriesPerDetector] = {detector.mutable_residual(), detector.mutable_delta(),
                                                   detector.mutable_s1(), detector.mutable_s2()};
    for (int s = 0; s < kSeriesPerDetector; ++s) {
      envelopes[s]->add_min(min_[base + s]);
      envelopes[s]->add_max(max_[base + s]);
    }
    detector.add_flags(flags_[d]);
    detector.add_state(formats::DetectorStateToProto(StateOfRank(worst_[d])));
  }
  const int base = detectors_ * kSeriesPerDetector;
  for (int c = 0; c < channels_; ++c) {
    message.mutable_inputs(c)->add_min(min_[base + c]);
    message.mutable_inputs(c)->add_max(max_[base + c]);
  }
}

std::vector<v1::DecimatedOutputs> Decimator::Take() { return std::exchange(ready_, {}); }

void Decimator::DoubleBucket() {
  if (bucket_samples_ >= kMaxBucketSamples) return;
  bucket_samples_ *= 2;
  // The open bucket [index L, (index+1) L) lies inside [(index/2) 2L, (index/2 + 1) 2L).
  index_ /= 2;
}

}  // namespace hotfire::server
