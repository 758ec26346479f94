#include "hotfire/client/unacked_batches.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "erase_front.h"

namespace hotfire::client {
namespace {

int64_t Size(const v1::SampleBatch& batch) { return batch.t_ns_size(); }

}  // namespace

void UnackedBatches::TrimFront(v1::SampleBatch* batch, int64_t count) {
  if (count <= 0) return;
  count = std::min<int64_t>(count, batch->t_ns_size());
  EraseFront(batch->mutable_t_ns(), count);
  for (v1::Column& column : *batch->mutable_columns()) EraseFront(column.mutable_values(), count);
  batch->set_first_sequence(batch->first_sequence() + count);
}

absl::Status UnackedBatches::Rebase(int64_t next_sequence) {
  if (!batches_.empty()) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot rebase to sequence ", next_sequence, " with ", batches_.size(), " batches held"));
  }
  next_sequence_ = next_sequence;
  return absl::OkStatus();
}

int64_t UnackedBatches::Push(v1::SampleBatch batch) {
  const int64_t first = next_sequence_;
  batch.set_first_sequence(first);
  next_sequence_ += Size(batch);
  samples_ += Size(batch);
  batches_.push_back(std::move(batch));
  return first;
}

int64_t UnackedBatches::Acknowledge(int64_t processed_through) {
  int64_t dropped = 0;
  while (!batches_.empty()) {
    v1::SampleBatch& front = batches_.front();
    const int64_t end = front.first_sequence() + Size(front);  // one past its last sample
    if (end - 1 <= processed_through) {
      dropped += Size(front);
      batches_.pop_front();
      continue;
    }
    if (front.first_sequence() <= processed_through) {
      const int64_t covered = processed_through - front.first_sequence() + 1;
      TrimFront(&front, covered);
      dropped += covered;
    }
    break;
  }
  samples_ -= dropped;
  return dropped;
}

absl::Status UnackedBatches::Resume(int64_t server_next_sequence) {
  if (server_next_sequence > next_sequence_) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the server expects sequence ", server_next_sequence, " but this client has assigned only up to ",
        next_sequence_ - 1, ": another writer has sent samples to this session"));
  }
  Acknowledge(server_next_sequence - 1);
  return absl::OkStatus();
}

int64_t UnackedBatches::DropConsumed(int64_t first_sequence, int64_t samples) {
  if (samples <= 0) return 0;
  const int64_t end = first_sequence + samples;
  int64_t dropped = 0;
  std::deque<v1::SampleBatch> kept;
  for (v1::SampleBatch& batch : batches_) {
    const int64_t b_first = batch.first_sequence();
    const int64_t b_end = b_first + Size(batch);
    if (b_end <= first_sequence || b_first >= end) {
      kept.push_back(std::move(batch));
      continue;
    }
    // Overlap: keep the parts before and after the consumed range (a batch is normally exactly
    // the rejected one; the split handles a server that names a different range).
    if (b_first < first_sequence) {
      const int64_t keep = first_sequence - b_first;
      v1::SampleBatch head;
      head.set_first_sequence(b_first);
      head.mutable_t_ns()->Add(batch.t_ns().begin(), batch.t_ns().begin() + keep);
      for (const v1::Column& c : batch.columns()) {
        v1::Column* column = head.add_columns();
        column->set_channel(c.channel());
        column->mutable_values()->Add(c.values().begin(),
                                      c.values().begin() + std::min<int64_t>(keep, c.values_size()));
      }
      kept.push_back(std::move(head));
    }
    const int64_t overlap = std::min(b_end, end) - std::max(b_first, first_sequence);
    dropped += overlap;
    if (b_end > end) {
      TrimFront(&batch, end - b_first);
      kept.push_back(std::move(batch));
    }
  }
  batches_ = std::move(kept);
  samples_ -= dropped;
  return dropped;
}

const v1::SampleBatch* UnackedBatches::BatchStartingAt(int64_t sequence) const {
  auto it = std::lower_bound(batches_.begin(), batches_.end(), sequence,
                             [](const v1::SampleBatch& b, int64_t s) { return b.first_sequence() < s; });
  if (it == batches_.end() || it->first_sequence() != sequence) return nullptr;
  return &*it;
}

int64_t UnackedBatches::NextHeldFrom(int64_t sequence) const {
  for (const v1::SampleBatch& batch : batches_) {
    // The start of the batch holding `sequence` (re-sending a sample the server already has is
    // harmless: it skips duplicates), or of the first one after it.
    if (batch.first_sequence() + Size(batch) > sequence) return batch.first_sequence();
  }
  return next_sequence_;
}

int64_t UnackedBatches::first_sequence() const {
  return batches_.empty() ? next_sequence_ : batches_.front().first_sequence();
}

}  // namespace hotfire::client
