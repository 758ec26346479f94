#include "hotfire/server/stream_attachment.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "hotfire/server/session.h"

namespace hotfire::server {

absl::StatusOr<ResumePlan> StreamAttachment::Plan(const v1::Attach& attach, int64_t next_sequence,
                                                  const HeldOutputs& outputs, const EventLog& events) const {
  if (!attach.session_id().empty() && attach.session_id() != session_id_) {
    return absl::InvalidArgumentError(
        absl::StrCat("attach.session_id: '", attach.session_id(), "' is not session ", session_id_));
  }
  ResumePlan plan;
  plan.mode = attach.mode();
  if (plan.mode == v1::OUTPUT_MODE_UNSPECIFIED) plan.mode = v1::OUTPUT_MODE_EVERY_SAMPLE;
  if (plan.mode != v1::OUTPUT_MODE_EVERY_SAMPLE && plan.mode != v1::OUTPUT_MODE_CHANGES) {
    return absl::InvalidArgumentError(absl::StrCat("attach.mode: unknown value ", static_cast<int>(attach.mode())));
  }
  const int64_t processed_through = next_sequence - 1;
  int64_t from = 0;
  if (attach.has_received_outputs()) {
    const int64_t received = attach.received_outputs_through();
    if (received > processed_through) {
      return absl::InvalidArgumentError(absl::StrCat("client claims outputs through ", received,
                                                     " but the session has processed through ", processed_through));
    }
    if (received < -1) {
      return absl::InvalidArgumentError(absl::StrCat("attach.received_outputs_through: must be >= -1, got ", received));
    }
    from = received + 1;
  }
  if (from < next_sequence && outputs.dropped_any && from <= outputs.last_dropped_sequence) {
    return absl::OutOfRangeError(
        absl::StrCat("outputs from sequence ", from, " are no longer held; the replay buffer holds ",
                     outputs.last >= outputs.first ? absl::StrCat(outputs.first, "..", outputs.last) : "nothing",
                     " (limit replay_buffer_samples=", outputs.capacity, ")"));
  }
  if (absl::Status s = events.CheckResume(attach.received_event_id()); !s.ok()) return s;
  plan.replay_outputs_from = std::min(from, next_sequence);
  plan.replay_events_after = attach.received_event_id();
  return plan;
}

StreamAttachment::Attached StreamAttachment::Attach(StreamSink* sink, v1::OutputMode mode, const std::string& client) {
  Attached attached;
  attached.took_over = sink_ != nullptr;
  if (attached.took_over) sink_->End(absl::AbortedError(absl::StrCat("taken over by a new attach from ", client)));
  attached.resumed = had_stream_;
  sink_ = sink;
  id_ = next_id_++;
  mode_ = mode;
  had_stream_ = true;
  attached.id = id_;
  return attached;
}

absl::Status StreamAttachment::Check(uint64_t id) const {
  if (sink_ == nullptr || id != id_) {
    return absl::AbortedError(absl::StrCat("attachment ", id, " is no longer attached to session ", session_id_,
                                           " (taken over or detached)"));
  }
  return absl::OkStatus();
}

bool StreamAttachment::Detach(uint64_t id) {
  if (id != id_) return false;
  sink_ = nullptr;
  return true;
}

void StreamAttachment::End(absl::Status status) {
  if (sink_ == nullptr) return;
  sink_->End(std::move(status));
  sink_ = nullptr;
}

}  // namespace hotfire::server
