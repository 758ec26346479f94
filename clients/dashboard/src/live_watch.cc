#include "hotfire/dashboard/live_watch.h"

#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "hotfire/formats/json_writer.h"
#include "hotfire/dashboard/watch_json.h"

namespace hotfire::dashboard {

using formats::JsonWriter;

LiveWatch::LiveWatch(client::SessionClient client, int backend, std::string session_id,
                     const LiveWatchOptions& options)
    : backend_(backend),
      session_id_(std::move(session_id)),
      options_(options),
      buffer_(options.max_events, options.max_bytes),
      last_reader_(absl::Now()),
      thread_([this, c = std::move(client)]() mutable { Run(std::move(c)); }) {}

LiveWatch::~LiveWatch() {
  canceller_.Cancel();
  thread_.join();
}

void LiveWatch::Run(client::SessionClient client) {
  v1::WatchRequest request;
  request.set_session_id(session_id_);
  request.set_max_points_per_second(options_.max_points_per_second);
  request.set_history_s(options_.history_s);
  request.set_include_inputs(true);
  int64_t t0_ns = 0;
  const absl::Status status = client.Watch(
      request,
      [&](const v1::WatchResponse& r) {
        const std::string type = WatchEventType(r);
        if (type.empty()) return true;  // a newer server's message
        if (r.has_session()) t0_ns = r.session().record().t0_ns();
        std::string data = WatchResponseJson(r, backend_, t0_ns);
        if (r.has_session()) {
          absl::MutexLock lock(&mu_);
          latest_session_ = data;
        }
        buffer_.Append(type, std::move(data));
        return true;
      },
      &canceller_);
  JsonWriter end;
  end.BeginObject()
      .Key("ok")
      .Bool(status.ok())
      .Key("code")
      .String(absl::StatusCodeToString(status.code()))
      .Key("message")
      .String(std::string(status.message()))
      .EndObject();
  buffer_.Append("end", end.str());
  buffer_.Close();
  ended_ = true;
}

std::string LiveWatch::latest_session_json() const {
  absl::MutexLock lock(&mu_);
  return latest_session_;
}

void LiveWatch::AddReader(absl::Time now) {
  absl::MutexLock lock(&mu_);
  ++readers_;
  last_reader_ = now;
}

void LiveWatch::RemoveReader(absl::Time now) {
  absl::MutexLock lock(&mu_);
  --readers_;
  last_reader_ = now;
}

int LiveWatch::readers() const {
  absl::MutexLock lock(&mu_);
  return readers_;
}

absl::Time LiveWatch::last_reader_time() const {
  absl::MutexLock lock(&mu_);
  return last_reader_;
}

}  // namespace hotfire::dashboard
