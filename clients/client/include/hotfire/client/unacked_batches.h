// UnackedBatches: the sample batches a bench client has queued or sent and the server has not yet
// acknowledged, with their sequence numbers. The resume bookkeeping of SampleStreamer, factored
// out so that it is tested without a network.
//
// Sequence numbers are the server's (proto SampleBatch.first_sequence): sample k of a run is k;
// Push assigns them consecutively from next_sequence(). Batches are kept in sequence order and
// contiguous except where a rejected batch was consumed (its numbers are gone for good). An
// acknowledgement (or a resumed stream's Attached.next_sequence) drops what the server has
// processed; a batch that an acknowledgement covers only in part is trimmed at the front, so the
// first kept batch always starts at the first unprocessed sample: re-sent from there, nothing is
// processed twice and nothing is skipped.
//
// Not thread-safe (SampleStreamer holds its mutex around it). Moves batches in and copies out.
#ifndef HOTFIRE_CLIENT_UNACKED_BATCHES_H_
#define HOTFIRE_CLIENT_UNACKED_BATCHES_H_

#include <cstdint>
#include <deque>

#include "absl/status/status.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::client {

class UnackedBatches {
 public:
  explicit UnackedBatches(int64_t next_sequence = 0) : next_sequence_(next_sequence) {}

  // Sets the first sequence number to assign, when nothing is held (the first Attached tells
  // it). FAILED_PRECONDITION if batches are held.
  absl::Status Rebase(int64_t next_sequence);

  // Keeps `batch` with first_sequence = next_sequence() (overwriting what it had) and returns
  // that number. An empty batch is kept as it is (the caller validates batches before).
  int64_t Push(v1::SampleBatch batch);

  // The server has processed every sample up to `processed_through` (Acknowledgement): drops
  // those samples, trimming a partly covered batch. Returns the samples dropped. An older
  // acknowledgement than one seen before drops nothing.
  int64_t Acknowledge(int64_t processed_through);

  // A resumed stream's Attached.next_sequence: everything before it is processed. Drops it like
  // Acknowledge(next_sequence - 1). FAILED_PRECONDITION, dropping nothing, if the server expects
  // a sequence number past next_sequence() (it processed samples this client never sent).
  absl::Status Resume(int64_t server_next_sequence);

  // A BatchRejected with consumed = true: the server skipped [first_sequence, first_sequence +
  // samples). Drops those samples from what is held (they are lost, not resent). Returns the
  // samples dropped.
  int64_t DropConsumed(int64_t first_sequence, int64_t samples);

  // The held batch that starts at `sequence`, or nullptr: SampleStreamer writes batches in order
  // from a cursor, which Acknowledge and Resume keep on batch boundaries.
  const v1::SampleBatch* BatchStartingAt(int64_t sequence) const;
  // The first_sequence of the held batch that holds `sequence` or, if none does, of the first one
  // after it; next_sequence() if none: where a writer's cursor goes when its batch was dropped
  // (consumed rejection).
  int64_t NextHeldFrom(int64_t sequence) const;

  int64_t next_sequence() const { return next_sequence_; }  // assigned to the next Push
  int64_t samples() const { return samples_; }             // samples held
  size_t batches() const { return batches_.size(); }
  bool empty() const { return batches_.empty(); }
  // First held sequence number; next_sequence() when empty.
  int64_t first_sequence() const;
  const std::deque<v1::SampleBatch>& held() const { return batches_; }

  // The first `count` samples removed from a batch's front (t_ns and every column); its
  // first_sequence advanced by `count`. count >= the batch's size empties it.
  static void TrimFront(v1::SampleBatch* batch, int64_t count);

 private:
  std::deque<v1::SampleBatch> batches_;
  int64_t next_sequence_ = 0;
  int64_t samples_ = 0;
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_UNACKED_BATCHES_H_
