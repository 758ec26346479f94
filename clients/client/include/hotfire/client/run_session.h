// The calls around one bench run's stream that every bench-side client makes the same way
// (`hotfire replay`, `hotfire stream`, the C API): create the run's session (idempotent on its
// run id, retried while the server cannot be reached), refuse a session that is not fresh, the
// streamer's options from the server's limits, and the events a close adds.
//
// Free functions; blocking where they call the server (CreateRunSession); thread-compatible.
#ifndef HOTFIRE_CLIENT_RUN_SESSION_H_
#define HOTFIRE_CLIENT_RUN_SESSION_H_

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "hotfire/client/backoff.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/client/session_client.h"
#include "hotfire/run_config.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::client {

// Hears of each failed attempt that is retried: the status and the delay before the next one.
using RetryListener = std::function<void(const absl::Status&, absl::Duration)>;

// CreateSession for `run_id` with `config` (its run_id replaced by `run_id`) and `record`,
// retried as RetryIdempotent does (CreateSession is idempotent on the run id). The server's
// status as it answered (FromGrpc), or the last transient one after `retry.give_up_after`.
absl::StatusOr<v1::CreateSessionResponse> CreateRunSession(const SessionClient& client, const std::string& run_id,
                                                           const RunConfig& config, v1::RunRecord record,
                                                           const BackoffOptions& retry,
                                                           const RetryListener& on_retry = {});

// OK for a session that is open and holds no sample yet. FAILED_PRECONDITION otherwise, with
// the message a person acts on: the run's id, the session's id, its state or its samples, and
// what to do (`go_on`, e.g. "replay with another --run_id"; `earlier`, what streamed those
// samples, e.g. "a replay before this one").
absl::Status CheckSessionIsFresh(const v1::Session& session, const std::string& run_id, const std::string& go_on,
                                 const std::string& earlier);

// The streamer's options for a run on a server with `info`'s limits: max_unacked_samples kept
// within half the server's replay buffer (what is in flight when a stream breaks must still be
// in that buffer on resume), batches bounded by the server's max_batch_samples, the stream's
// give-up time.
StreamerOptions StreamerOptionsFor(const v1::ServerInfo& info, v1::OutputMode mode, std::string client_name,
                                   int64_t max_unacked_samples, absl::Duration give_up_after);

// The events of `summary` after `last_seen_id` (those the close itself produced, e.g. the
// CLEARED events of episodes it ended), in id order.
std::vector<v1::AlarmEvent> EventsAfter(const v1::RunSummary& summary, uint64_t last_seen_id);

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_RUN_SESSION_H_
