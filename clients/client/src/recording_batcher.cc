#include "hotfire/client/recording_batcher.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace hotfire::client {

absl::StatusOr<RecordingBatcher> RecordingBatcher::Create(const Recording& recording, const RunConfig& config,
                                                          int64_t batch_samples) {
  if (batch_samples < 1) {
    return absl::InvalidArgumentError(absl::StrCat("batch_samples: must be >= 1, got ", batch_samples));
  }
  std::vector<std::string> channels;
  std::vector<int> columns;
  for (size_t c = 0; c < config.channels.size(); ++c) {
    const int column = recording.ChannelIndex(config.channels[c].name);
    if (column < 0) {
      return absl::InvalidArgumentError(absl::StrCat("the recording has no column '", config.channels[c].name,
                                                     "' for channels[", c, "] of the configuration (columns: ",
                                                     absl::StrJoin(recording.channel_names, ", "), ")"));
    }
    channels.push_back(config.channels[c].name);
    columns.push_back(column);
  }
  return RecordingBatcher(&recording, std::move(channels), std::move(columns), batch_samples);
}

int64_t RecordingBatcher::batch_count() const { return (recording_->size() + batch_samples_ - 1) / batch_samples_; }

int64_t RecordingBatcher::size(int64_t batch) const {
  return std::min(batch_samples_, recording_->size() - first_sample(batch));
}

int64_t RecordingBatcher::last_time_ns(int64_t batch) const {
  return recording_->time_ns[first_sample(batch) + size(batch) - 1];
}

v1::SampleBatch RecordingBatcher::Batch(int64_t batch) const {
  const int64_t first = first_sample(batch);
  const int64_t n = size(batch);
  v1::SampleBatch out;
  out.mutable_t_ns()->Add(recording_->time_ns.begin() + first, recording_->time_ns.begin() + first + n);
  for (size_t c = 0; c < channels_.size(); ++c) {
    v1::Column* column = out.add_columns();
    column->set_channel(channels_[c]);
    const std::vector<double>& values = recording_->columns[columns_[c]];
    column->mutable_values()->Add(values.begin() + first, values.begin() + first + n);
  }
  return out;
}

}  // namespace hotfire::client
