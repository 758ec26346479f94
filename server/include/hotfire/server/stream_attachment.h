// StreamAttachment: which bench stream is attached to a session, and where a (re)attaching
// stream resumes: the resume cursor of the Attach protocol (docs/protocol.md).
//
// One stream at a time: Attach ends the previous one with ABORTED ("taken over") and hands out
// a new attachment id (1, 2, ...); only the current id may send batches and controls (Check) or
// detach. A stream attaching after any stream (or a recovered run's batches) is a resume.
//
// The cursor: a client that received the outputs through sequence r (attach.has_received_outputs)
// gets the held outputs of sequences r+1 .. next_sequence-1 again, and a client that received
// events through id e gets the held events after e. What it asks for must have been produced
// (else INVALID_ARGUMENT) and still be held (else OUT_OF_RANGE, naming what is).
//
// Not thread-safe (the session's mutex guards it); the sink is called under it and must not block.
#ifndef HOTFIRE_SERVER_STREAM_ATTACHMENT_H_
#define HOTFIRE_SERVER_STREAM_ATTACHMENT_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/server/event_log.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

class StreamSink;  // session.h

// The sequence numbers whose outputs a session still holds (its replay buffer).
struct HeldOutputs {
  int64_t first = 0;  // held: [first, last] (some may be missing: rejected batches)
  int64_t last = -1;
  bool dropped_any = false;           // older ones were dropped ...
  int64_t last_dropped_sequence = -1;  // ... through this one
  int64_t capacity = 0;               // replay_buffer_samples, for the message
};

// Where a resume starts.
struct ResumePlan {
  v1::OutputMode mode = v1::OUTPUT_MODE_EVERY_SAMPLE;  // UNSPECIFIED resolved
  int64_t replay_outputs_from = 0;                      // == next_sequence: no output to replay
  uint64_t replay_events_after = 0;                     // ids > this are replayed
};

class StreamAttachment {
 public:
  explicit StreamAttachment(std::string session_id) : session_id_(std::move(session_id)) {}

  // Checks `attach` against the session (at `next_sequence`, holding `outputs` and `events`):
  // INVALID_ARGUMENT for another session's id, an unknown mode or outputs/events never
  // produced; OUT_OF_RANGE for outputs or events no longer held.
  absl::StatusOr<ResumePlan> Plan(const v1::Attach& attach, int64_t next_sequence, const HeldOutputs& outputs,
                                  const EventLog& events) const;

  struct Attached {
    uint64_t id = 0;
    bool took_over = false;  // a stream was attached and is ended (ABORTED)
    bool resumed = false;    // a stream was attached before
  };
  // `sink` becomes the attached stream, in `mode`; `client` names it in the previous stream's
  // ABORTED message.
  Attached Attach(StreamSink* sink, v1::OutputMode mode, const std::string& client);
  // OK if `id` is the current attachment; ABORTED if it was taken over or detached.
  absl::Status Check(uint64_t id) const;
  // Whether `id` was the current attachment (now detached).
  bool Detach(uint64_t id);
  // Ends the attached stream with `status` (nothing attached: nothing) and detaches it.
  void End(absl::Status status);
  // The batches of a recovered run came from a stream: the next attach is a resume.
  void MarkHadStream() { had_stream_ = true; }

  StreamSink* sink() const { return sink_; }  // null: none attached
  v1::OutputMode mode() const { return mode_; }

 private:
  const std::string session_id_;
  StreamSink* sink_ = nullptr;
  uint64_t id_ = 0;
  uint64_t next_id_ = 1;
  v1::OutputMode mode_ = v1::OUTPUT_MODE_EVERY_SAMPLE;
  bool had_stream_ = false;
};

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_STREAM_ATTACHMENT_H_
