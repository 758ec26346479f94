#include "hotfire/client/run_session.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "hotfire/client/retry.h"
#include "hotfire/client/state_names.h"
#include "hotfire/formats/run_config_proto.h"

namespace hotfire::client {

absl::StatusOr<v1::CreateSessionResponse> CreateRunSession(const SessionClient& client, const std::string& run_id,
                                                           const RunConfig& config, v1::RunRecord record,
                                                           const BackoffOptions& retry, const RetryListener& on_retry) {
  v1::CreateSessionRequest create;
  create.set_run_id(run_id);
  *create.mutable_config() = formats::RunConfigToProto(config);
  create.mutable_config()->set_run_id(run_id);
  *create.mutable_record() = std::move(record);
  return RetryIdempotent<v1::CreateSessionResponse>(
      client.channel(), retry, [&] { return client.CreateSession(create); }, on_retry);
}

absl::Status CheckSessionIsFresh(const v1::Session& session, const std::string& run_id, const std::string& go_on,
                                 const std::string& earlier) {
  if (session.state() != v1::SESSION_STATE_OPEN) {
    return absl::FailedPreconditionError(absl::StrCat("run '", run_id, "' already has session ", session.session_id(),
                                                      ", which is ", SessionStateName(session.state()), "; ", go_on));
  }
  if (session.next_sequence() > 0) {
    return absl::FailedPreconditionError(absl::StrCat(
        "run '", run_id, "' already has session ", session.session_id(), " with ", session.next_sequence(),
        " samples streamed (", earlier, "); ", go_on, ", or close it with `hotfire sessions close --session ",
        session.session_id(), "`"));
  }
  return absl::OkStatus();
}

StreamerOptions StreamerOptionsFor(const v1::ServerInfo& info, v1::OutputMode mode, std::string client_name,
                                   int64_t max_unacked_samples, absl::Duration give_up_after) {
  StreamerOptions options;
  options.mode = mode;
  options.client = std::move(client_name);
  options.max_unacked_samples = max_unacked_samples;
  if (const int64_t held = info.limits().replay_buffer_samples(); held > 1) {
    options.max_unacked_samples = std::min<int64_t>(options.max_unacked_samples, held / 2);
  }
  options.max_batch_samples = info.limits().max_batch_samples();
  options.backoff.give_up_after = give_up_after;
  return options;
}

std::vector<v1::AlarmEvent> EventsAfter(const v1::RunSummary& summary, uint64_t last_seen_id) {
  std::vector<v1::AlarmEvent> events;
  for (const v1::AlarmEvent& e : summary.alarms()) {
    if (e.id() > last_seen_id) events.push_back(e);
  }
  return events;
}

}  // namespace hotfire::client
