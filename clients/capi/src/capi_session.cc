#include "capi_session.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "hotfire/client/retry.h"
#include "hotfire/client/run_session.h"
#include "hotfire/client/session_client.h"
#include "hotfire/formats/run_config_json.h"

namespace hotfire::capi {
namespace {

// What a send may add to the unread outputs: the bound of hotfire_c.h, in samples.
int64_t MaxUnreadSamples(int detectors) { return HOTFIRE_MAX_UNREAD_OUTPUTS / std::max(1, detectors); }

client::BackoffOptions Retry(const ClientSettings& settings) {
  client::BackoffOptions backoff;
  backoff.give_up_after = settings.give_up;
  return backoff;
}

}  // namespace

Session::Session(const ClientSettings& settings, v1::Session session, std::vector<std::string> channels,
                 bool keep_outputs, int32_t server_max_batch)
    : settings_(settings),
      session_(std::move(session)),
      channels_(std::move(channels)),
      keep_outputs_(keep_outputs),
      server_max_batch_(server_max_batch),
      inbox_(session_.detectors_size(), HOTFIRE_MAX_UNREAD_EVENTS) {}

Session::~Session() {
  if (run_) run_->Stop();
}

absl::StatusOr<std::unique_ptr<Session>> Session::Open(const ClientSettings& settings, const std::string& run_id,
                                                       std::string_view config_json, bool keep_outputs,
                                                       const client::KeepRunOptions& keep) {
  absl::StatusOr<RunConfig> config = formats::ParseRunConfigJson(config_json, "config_json");
  if (!config.ok()) return config.status();
  // Behind a proxy routing by run (docs/scaling.md) every call of the run carries its id.
  client::ConnectionOptions connection = settings.connection;
  connection.run_id = run_id;
  absl::StatusOr<client::SessionClient> sessions = client::SessionClient::Connect(connection);
  if (!sessions.ok()) return sessions.status();
  const absl::StatusOr<v1::ServerInfo> info = client::RetryIdempotent<v1::ServerInfo>(
      sessions->channel(), Retry(settings), [&] { return sessions->GetServerInfo(); });
  if (!info.ok()) return client::WithMessage(info.status(), absl::StrCat("GetServerInfo on ", connection.target, ": ", info.status().message()));
  v1::RunRecord record;
  record.set_description("streamed through the C API");
  absl::StatusOr<v1::CreateSessionResponse> created =
      client::CreateRunSession(*sessions, run_id, *config, record, Retry(settings));
  if (!created.ok()) {
    return client::WithMessage(created.status(),
                               absl::StrCat("CreateSession for run '", run_id, "': ", created.status().message()));
  }
  if (absl::Status fresh = client::CheckSessionIsFresh(created->session(), run_id, "open it with another run id",
                                                       "an earlier stream of the run");
      !fresh.ok()) {
    return fresh;
  }
  std::vector<std::string> channels;
  for (const auto& c : created->session().config().channels()) channels.push_back(c.name());
  connection.instance = created->session().instance();  // the proxy's pin, from now on

  std::unique_ptr<Session> session(new Session(settings, created->session(), std::move(channels), keep_outputs,
                                               info->limits().max_batch_samples()));
  const v1::OutputMode mode = keep_outputs ? v1::OUTPUT_MODE_EVERY_SAMPLE : v1::OUTPUT_MODE_CHANGES;
  client::KeptRunSpec spec;
  spec.connection = connection;
  spec.run_id = run_id;
  spec.config = *std::move(config);
  spec.record = record;
  spec.streamer = client::StreamerOptionsFor(*info, mode, "hotfire-c/1.0", /*max_unacked_samples=*/20'000,
                                             keep.enabled ? keep.move_after : settings.give_up);
  spec.retry = Retry(settings);
  spec.keep = keep;
  absl::StatusOr<std::unique_ptr<client::KeptRun>> run =
      client::KeptRun::Start(std::move(spec), sessions->channel(), created->session(), &session->inbox_);
  if (!run.ok()) return client::WithMessage(run.status(), absl::StrCat("StreamSamples: ", run.status().message()));
  session->run_ = *std::move(run);
  return session;
}

absl::StatusOr<int64_t> Session::Send(const int64_t* t_ns, int64_t n_samples, const double* values,
                                      int32_t n_channels, int32_t layout) {
  if (n_samples < 1 || n_samples > HOTFIRE_MAX_BATCH_SAMPLES) {
    return absl::InvalidArgumentError(
        absl::StrCat("n_samples: must be in [1, ", HOTFIRE_MAX_BATCH_SAMPLES, "], got ", n_samples));
  }
  if (server_max_batch_ > 0 && n_samples > server_max_batch_) {
    return absl::InvalidArgumentError(
        absl::StrCat("n_samples: ", n_samples, " exceeds the server's limit of ", server_max_batch_, " per batch"));
  }
  if (n_channels != static_cast<int32_t>(channels_.size())) {
    return absl::InvalidArgumentError(absl::StrCat("n_channels: the session has ", channels_.size(),
                                                   " channels (hotfire_session_channel_count), got ", n_channels));
  }
  if (layout != HOTFIRE_ROW_MAJOR && layout != HOTFIRE_COLUMN_MAJOR) {
    return absl::InvalidArgumentError(
        absl::StrCat("layout: HOTFIRE_ROW_MAJOR (0) or HOTFIRE_COLUMN_MAJOR (1), got ", layout));
  }
  for (int64_t i = 1; i < n_samples; ++i) {
    if (t_ns[i] <= t_ns[i - 1]) {
      return absl::InvalidArgumentError(absl::StrCat("t_ns[", i, "] = ", t_ns[i], " is not after t_ns[", i - 1,
                                                     "] = ", t_ns[i - 1], ": times must increase"));
    }
  }
  absl::MutexLock lock(&send_mu_);
  if (closing_) return absl::FailedPreconditionError("hotfire_session_send after hotfire_session_close");
  if (keep_outputs_) {
    // Every sample sent comes back as outputs: what is unread plus what is on its way plus this
    // batch must fit the bound, so the stream's handler never has to block or drop.
    const int64_t in_flight = run_->next_sequence() - (inbox_.received_through() + 1);
    const int64_t pending = inbox_.unread_samples() + in_flight;
    const int64_t limit = MaxUnreadSamples(detectors());
    if (pending + n_samples > limit) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "unread outputs: ", pending, " samples' outputs are unread or on their way and this batch adds ", n_samples,
          ", past the bound of ", limit, " samples (HOTFIRE_MAX_UNREAD_OUTPUTS / ", detectors(),
          " detectors); read outputs with hotfire_session_read_outputs, then send again (nothing was sent)"));
    }
  }
  v1::SampleBatch batch;
  batch.mutable_t_ns()->Add(t_ns, t_ns + n_samples);
  for (int32_t c = 0; c < n_channels; ++c) {
    v1::Column* column = batch.add_columns();
    column->set_channel(channels_[static_cast<size_t>(c)]);
    column->mutable_values()->Reserve(static_cast<int>(n_samples));
    if (layout == HOTFIRE_COLUMN_MAJOR) {
      const double* first = values + static_cast<int64_t>(c) * n_samples;
      column->mutable_values()->Add(first, first + n_samples);
    } else {
      for (int64_t i = 0; i < n_samples; ++i) column->add_values(values[i * n_channels + c]);
    }
  }
  // Kept: RESOURCE_EXHAUSTED past the keep limit, nothing sent (KeptRun::Send).
  return run_->Send(std::move(batch));
}

absl::Status Session::ReadOutputs(int64_t* t_ns, int64_t max_samples, hotfire_output* outputs, int64_t capacity,
                                  absl::Duration timeout, Inbox::Read* read) {
  *read = Inbox::Read();
  if (!keep_outputs_) {
    return absl::FailedPreconditionError("hotfire_session_read_outputs: the session was opened with keep_outputs = 0");
  }
  if (max_samples < 0) return absl::InvalidArgumentError(absl::StrCat("max_samples: must be >= 0, got ", max_samples));
  const int64_t detectors = std::max(1, this->detectors());
  if (capacity < 0 || capacity / detectors < max_samples) {
    return absl::InvalidArgumentError(absl::StrCat("outputs_capacity: ", capacity, " elements cannot hold ",
                                                   max_samples, " samples of ", this->detectors(),
                                                   " detectors (max_samples * detectors)"));
  }
  return inbox_.ReadOutputs(t_ns, outputs, max_samples, timeout, read);
}

absl::Status Session::ReadEvents(hotfire_event* events, int64_t capacity, absl::Duration timeout, int64_t* count) {
  *count = 0;
  if (capacity < 0) return absl::InvalidArgumentError(absl::StrCat("capacity: must be >= 0, got ", capacity));
  return inbox_.ReadEvents(events, capacity, timeout, count);
}

absl::StatusOr<hotfire_summary> Session::Close(const std::string& reason) {
  if (summary_) return *summary_;
  {
    absl::MutexLock lock(&send_mu_);
    closing_ = true;
  }
  if (absl::Status finished = run_->Finish(); !finished.ok()) {
    const client::StreamerStats stats = run_->stats();
    return client::WithMessage(
        finished, absl::StrCat("streaming session ", run_->session().session_id(), ": ", finished.message(), " (",
                               stats.processed_through + 1, " of ", run_->next_sequence(),
                               " samples acknowledged; the session was not closed)"));
  }
  // Retried; a session lost at the close moves a kept run and closes it there. The close's own
  // events (the episodes it ends) reach the inbox through the handler, once.
  absl::StatusOr<v1::RunSummary> closed = run_->Close(reason);
  if (!closed.ok()) {
    return client::WithMessage(
        closed.status(), absl::StrCat("CloseSession ", run_->session().session_id(), ": ", closed.status().message()));
  }
  const v1::SessionCounts& counts = closed->session().counts();
  hotfire_summary s{};
  s.samples_processed = counts.samples_processed();
  s.samples_rejected = counts.samples_rejected();
  s.batches_processed = counts.batches_processed();
  s.batches_rejected = counts.batches_rejected();
  s.alarms_raised = counts.alarms_raised();
  s.alarms_acknowledged = counts.alarms_acknowledged();
  s.invalid_input_samples = counts.invalid_input_samples();
  s.first_t_ns = closed->first_t_ns();
  s.last_t_ns = closed->last_t_ns();
  s.events = closed->alarms_size();
  s.events_dropped = inbox_.events_dropped();
  s.reconnects = run_->stats().reconnects;
  summary_ = s;
  return s;
}

}  // namespace hotfire::capi
