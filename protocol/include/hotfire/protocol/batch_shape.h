// BatchShape: the rules a SampleBatch's shape must meet for a session, written once for both
// sides of the bench stream. hotfired rejects a batch that breaks them in the stream
// (BatchRejected with the reason and message returned here; server/src/session.cc); the client
// library checks the same rules before it sends (SampleStreamer::Send, INVALID_ARGUMENT with the
// same message), so a bench engineer reads one text for one mistake wherever it is caught.
//
// The rules, in the order they are checked (the first broken one is reported):
//   size (CheckSize; nothing is consumed by the server):
//     1. t_ns is not empty                                          REASON_EMPTY
//     2. t_ns has at most max_batch_samples samples (when > 0)       REASON_TOO_LARGE
//   columns (CheckColumns; the server consumes the batch's new sequence numbers), per column j
//   in order:
//     3. its channel is one of the session's                         REASON_UNKNOWN_CHANNEL
//     4. no earlier column names the same channel                    REASON_DUPLICATE_CHANNEL
//     5. it has exactly as many values as t_ns                       REASON_RAGGED
//   then, per channel of the session in order:
//     6. some column names it                                        REASON_MISSING_CHANNEL
// The server checks the sequence numbers (state, not shape) between the two steps. Values and
// times are not checked here: a NaN, or a time that does not increase, is the engine's defined
// outcome (counted as invalid input), not a malformed batch.
//
// Messages name the column, the channel and the counts (docs/service.md lists them); channel
// names in them are the session's or the column's as sent, which the server bounds
// (max_string_length; a column's channel that is no channel is cut to 256 characters here).
//
// Immutable after Create: every method is const and thread-safe.
#ifndef HOTFIRE_PROTOCOL_BATCH_SHAPE_H_
#define HOTFIRE_PROTOCOL_BATCH_SHAPE_H_

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::protocol {

// A broken rule: the rejection's reason and a message naming what and where.
struct BatchProblem {
  v1::BatchRejected::Reason reason = v1::BatchRejected::REASON_UNSPECIFIED;
  std::string message;
};

class BatchShape {
 public:
  // `channels`: the session's channel names in the configuration's order (each non-empty, each
  // once). `max_batch_samples`: the server's limit on samples per batch (Limits in ServerInfo),
  // 0 for none (a client that does not know it). INVALID_ARGUMENT otherwise.
  static absl::StatusOr<BatchShape> Create(std::vector<std::string> channels, int32_t max_batch_samples);

  // Rules 1-2.
  std::optional<BatchProblem> CheckSize(const v1::SampleBatch& batch) const;
  // Rules 3-6. When they hold, column_of_channel[c] is the index in batch.columns() of the
  // session's channel c. `column_of_channel` must have channel_count() elements (scratch space
  // the caller owns, so the server's per-batch check allocates nothing); on a problem its
  // contents are unspecified.
  std::optional<BatchProblem> CheckColumns(const v1::SampleBatch& batch, std::span<int> column_of_channel) const;
  // Rules 1-6, for a client, which has no sequence numbers to check between them.
  std::optional<BatchProblem> Check(const v1::SampleBatch& batch, std::span<int> column_of_channel) const;

  int channel_count() const { return static_cast<int>(channels_.size()); }
  const std::vector<std::string>& channels() const { return channels_; }
  int32_t max_batch_samples() const { return max_batch_samples_; }

 private:
  BatchShape(std::vector<std::string> channels, absl::flat_hash_map<std::string, int> index, int32_t max_batch_samples);

  std::vector<std::string> channels_;
  absl::flat_hash_map<std::string, int> index_;  // channel name -> position in channels_
  int32_t max_batch_samples_;
};

}  // namespace hotfire::protocol

#endif  // HOTFIRE_PROTOCOL_BATCH_SHAPE_H_
