// Decimator: one watcher's min/max envelopes of a session's outputs (and optionally inputs) over
// buckets of consecutive sequence numbers, for WatchSession.
//
// Buckets are aligned to sequence numbers: with a bucket length of L samples, bucket k covers
// sequences [k L, (k+1) L), so two watchers at the same rate see the same envelopes. A bucket is
// emitted once it is complete (the session's next_sequence has passed its end), never partially
// (except by Flush, at the end of the run). Per series the envelope is the min and max ignoring
// NaN (all NaN: NaN); flags are OR-ed; the state is the least-monitoring one seen, in the order
// input_invalid > disarmed > warming_up > calibrating > monitoring. Inputs are the raw values in
// the channel's unit, as sent. A sequence number consumed by a rejected batch has no sample: its
// bucket simply holds fewer samples (DecimatedOutputs.samples).
//
// Doubling the bucket length (a slow watcher) keeps the alignment: the open bucket becomes part
// of the enclosing bucket of twice the length.
//
// Value type; not thread-safe (the session's mutex guards it).
#ifndef HOTFIRE_SERVER_SRC_DECIMATOR_H_
#define HOTFIRE_SERVER_SRC_DECIMATOR_H_

#include <cstdint>
#include <span>
#include <vector>

#include "hotfire/detector_output.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

// The bucket length for a rate: max(1, ceil(sample_rate_hz / points_per_second)); a rate of 0
// (every sample) or a sample rate of 0 gives 1.
int64_t BucketSamples(double sample_rate_hz, double points_per_second);

class Decimator {
 public:
  // `max_buckets_per_message`: a DecimatedOutputs holds at most this many buckets (<= 0: no bound).
  Decimator(int64_t bucket_samples, int detectors, int channels, bool include_inputs,
            int32_t max_buckets_per_message);

  // One processed sample (sequences increasing). `inputs`: channels values (ignored without
  // include_inputs).
  void Add(int64_t sequence, int64_t t_ns, std::span<const DetectorOutput> row, std::span<const double> inputs);
  // Emits the open bucket if next_sequence is past its end.
  void CloseIfComplete(int64_t next_sequence);
  // Emits the open bucket whatever its fill (the run ended).
  void Flush();
  // The messages ready to send, in order; empties them.
  std::vector<v1::DecimatedOutputs> Take();

  void DoubleBucket();
  int64_t bucket_samples() const { return bucket_samples_; }

 private:
  enum Series { kResidual = 0, kDelta = 1, kS1 = 2, kS2 = 3, kSeriesPerDetector = 4 };
  void CloseOpen();

  int64_t bucket_samples_;
  int detectors_;
  int channels_;
  bool include_inputs_;
  int32_t max_buckets_per_message_;

  bool open_ = false;
  int64_t index_ = 0;  // of the open bucket
  int64_t first_sequence_ = 0;
  int64_t t_start_ns_ = 0;
  int64_t t_end_ns_ = 0;
  int32_t samples_ = 0;
  std::vector<double> min_;  // detectors * kSeriesPerDetector, then channels
  std::vector<double> max_;
  std::vector<uint32_t> flags_;
  std::vector<int> worst_;   // StateRank per detector

  std::vector<v1::DecimatedOutputs> ready_;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_SRC_DECIMATOR_H_
