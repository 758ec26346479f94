// Session: one bench run's session behind a hotfire_session handle. Open creates (or finds
// again) the run's session with CreateRunSession and streams it through a client::KeptRun whose
// handler is an Inbox (kept or not: hotfire_session_open_kept); Send turns the caller's arrays
// into a SampleBatch; Close finishes the stream, closes the run's last session and keeps the
// summary (a second Close returns it again).
//
// Errors are absl::Status with messages that name the argument or the server's answer; the C
// layer (hotfire_c.cc) checks pointers and turns them into hotfire_status + hotfire_last_error.
// Thread-safety as hotfire_c.h says of a hotfire_session: Send, the reads and the accessors may
// run concurrently; Close must not run with any other call.
#ifndef HOTFIRE_CLIENTS_CAPI_CAPI_SESSION_H_
#define HOTFIRE_CLIENTS_CAPI_CAPI_SESSION_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "hotfire/client/connection.h"
#include "hotfire/client/kept_run.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/hotfire_c.h"
#include "hotfire/v1/session_service.pb.h"
#include "inbox.h"

namespace hotfire::capi {

// What hotfire_connect checked: where and how to reach hotfired.
struct ClientSettings {
  client::ConnectionOptions connection;
  absl::Duration give_up = absl::Seconds(300);
};

class Session {
 public:
  // `keep`: the keep-the-run options (enabled false: a lost session is the caller's error).
  static absl::StatusOr<std::unique_ptr<Session>> Open(const ClientSettings& settings, const std::string& run_id,
                                                       std::string_view config_json, bool keep_outputs,
                                                       const client::KeepRunOptions& keep = {});
  ~Session();

  // The sequence number of the batch's first sample. Arrays as hotfire_session_send says
  // (pointers already checked not to be null).
  absl::StatusOr<int64_t> Send(const int64_t* t_ns, int64_t n_samples, const double* values, int32_t n_channels,
                               int32_t layout);
  absl::Status ReadOutputs(int64_t* t_ns, int64_t max_samples, hotfire_output* outputs, int64_t capacity,
                           absl::Duration timeout, Inbox::Read* read);
  absl::Status ReadEvents(hotfire_event* events, int64_t capacity, absl::Duration timeout, int64_t* count);
  absl::StatusOr<hotfire_summary> Close(const std::string& reason);

  // The run's first session's id (a kept run that moved has another now: moves() > 0).
  const std::string& id() const { return session_.session_id(); }
  int moves() const { return run_->moves(); }
  const std::vector<std::string>& channels() const { return channels_; }
  int detectors() const { return session_.detectors_size(); }
  const v1::DetectorInfo& detector(int d) const { return session_.detectors(d); }

 private:
  Session(const ClientSettings& settings, v1::Session session, std::vector<std::string> channels, bool keep_outputs,
          int32_t server_max_batch);

  const ClientSettings settings_;
  const v1::Session session_;
  const std::vector<std::string> channels_;
  const bool keep_outputs_;
  const int32_t server_max_batch_;  // 0: the server states none
  Inbox inbox_;
  std::unique_ptr<client::KeptRun> run_;

  absl::Mutex send_mu_;  // one Send at a time: the bound on unread outputs is checked, then sent
  bool closing_ = false;  // set by Close (which runs alone)
  std::optional<hotfire_summary> summary_;
};

}  // namespace hotfire::capi

#endif  // HOTFIRE_CLIENTS_CAPI_CAPI_SESSION_H_
