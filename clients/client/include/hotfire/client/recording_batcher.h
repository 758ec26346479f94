// RecordingBatcher: cuts a CSV recording (hotfire::Recording) into the SampleBatch messages a
// replay sends: consecutive runs of `batch_samples` samples (the last one shorter), one column
// per channel of the run's configuration, named as the configuration names it and taken from
// the recording's column of that name, values as they are (the channel's own unit; the server
// converts, as the offline tool does). first_sequence is left 0: the streamer assigns it.
//
// Immutable after Create; thread-safe to read. Holds a reference to the recording, which must
// outlive it.
#ifndef HOTFIRE_CLIENT_RECORDING_BATCHER_H_
#define HOTFIRE_CLIENT_RECORDING_BATCHER_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "hotfire/recording.h"
#include "hotfire/run_config.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::client {

class RecordingBatcher {
 public:
  // INVALID_ARGUMENT: batch_samples < 1 ("batch_samples: must be >= 1, got 0"); a configured
  // channel with no column in the recording (naming the channel, its index and the columns).
  static absl::StatusOr<RecordingBatcher> Create(const Recording& recording, const RunConfig& config,
                                                 int64_t batch_samples);

  int64_t batch_count() const;
  int64_t samples() const { return recording_->size(); }
  int64_t batch_samples() const { return batch_samples_; }
  // Index of the batch's first sample in the recording, and its number of samples.
  int64_t first_sample(int64_t batch) const { return batch * batch_samples_; }
  int64_t size(int64_t batch) const;
  // Time of the batch's last sample: a real-time replay sends a batch once it has been "acquired".
  int64_t last_time_ns(int64_t batch) const;
  // The batch, 0 <= batch < batch_count().
  v1::SampleBatch Batch(int64_t batch) const;

 private:
  RecordingBatcher(const Recording* recording, std::vector<std::string> channels, std::vector<int> columns,
                   int64_t batch_samples)
      : recording_(recording), channels_(std::move(channels)), columns_(std::move(columns)),
        batch_samples_(batch_samples) {}
  const Recording* recording_;
  std::vector<std::string> channels_;  // configuration's channel names, in its order
  std::vector<int> columns_;           // their columns in the recording
  int64_t batch_samples_;
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_RECORDING_BATCHER_H_
