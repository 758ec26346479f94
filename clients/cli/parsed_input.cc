#include "parsed_input.h"

#include <algorithm>
#include <utility>

#include "hotfire/client/recording_batcher.h"
#include "hotfire/recording.h"

namespace hotfire::cli {

void ParsedInput::StartClock(absl::Time now) {
  if (parser_.pending_rows() > 0 && oldest_since_ == absl::InfiniteFuture()) oldest_since_ = now;
}

absl::Status ParsedInput::Feed(std::string_view bytes, absl::Time now) {
  absl::Status status = parser_.Feed(bytes);
  StartClock(now);
  return status;
}

absl::Status ParsedInput::Finish(absl::Time now) {
  absl::Status status = parser_.Finish();
  StartClock(now);
  return status;
}

bool ParsedInput::Due(absl::Time now) const {
  return parser_.pending_rows() >= batch_samples_ ||
         (parser_.pending_rows() > 0 && now - oldest_since_ >= max_delay_);
}

absl::Duration ParsedInput::WaitAllowed(absl::Time now) const {
  if (parser_.pending_rows() == 0) return absl::InfiniteDuration();
  return std::max(absl::ZeroDuration(), oldest_since_ + max_delay_ - now);
}

absl::StatusOr<std::vector<v1::SampleBatch>> ParsedInput::TakeBatches(Recording* rows_out) {
  formats::SampleBlock block;
  parser_.TakeRows(&block);
  oldest_since_ = absl::InfiniteFuture();
  std::vector<v1::SampleBatch> batches;
  Recording rows;
  rows.channel_names = parser_.channel_names();
  rows.time_ns = std::move(block.time_ns);
  rows.columns = std::move(block.columns);
  // Also with no row: a configured channel missing from the header is said at the header.
  absl::StatusOr<client::RecordingBatcher> batcher = client::RecordingBatcher::Create(rows, *config_, batch_samples_);
  if (!batcher.ok()) return batcher.status();
  for (int64_t b = 0; b < batcher->batch_count(); ++b) batches.push_back(batcher->Batch(b));
  if (rows_out != nullptr) *rows_out = std::move(rows);
  return batches;
}

}  // namespace hotfire::cli
