// DeliveryCursor: what a bench client has delivered to its handler, so that a resumed stream
// delivers every output and event exactly once. Its position is what Attach tells the server
// (received_outputs_through, received_event_id); the server then re-sends from its replay buffer
// only what came after. Admit also filters what arrives, so a replay that starts before the
// cursor (or a duplicate) is trimmed here rather than handed to the handler twice.
//
// Sequence numbers are samples' (proto Outputs.first_sequence); event ids are AlarmEvent.id,
// increasing from 1 within a session. Outputs of samples the server rejected (consumed) never
// come: a jump forward is not an error, it moves the cursor.
//
// Not thread-safe (SampleStreamer holds its mutex around it).
#ifndef HOTFIRE_CLIENT_DELIVERY_CURSOR_H_
#define HOTFIRE_CLIENT_DELIVERY_CURSOR_H_

#include <cstdint>

#include "hotfire/v1/session_service.pb.h"

namespace hotfire::client {

class DeliveryCursor {
 public:
  // outputs_through: the last sample whose outputs were delivered, -1 for none.
  explicit DeliveryCursor(int64_t outputs_through = -1, uint64_t event_id = 0)
      : outputs_through_(outputs_through), event_id_(event_id) {}

  // Removes from `outputs` the samples at or before outputs_through() (every series trimmed
  // alike) and advances the cursor to its last sample. False when nothing new remains (deliver
  // nothing).
  bool Admit(v1::Outputs* outputs);
  // The same for OUTPUT_MODE_CHANGES: drops the changes at or before outputs_through(); true
  // (deliver) when last_sequence is past the cursor, even with no change left (the samples were
  // seen).
  bool Admit(v1::DetectorChanges* changes);
  // True (deliver) for an event id past event_id(), which it becomes.
  bool Admit(const v1::AlarmEvent& event);

  bool has_outputs() const { return outputs_through_ >= 0; }
  int64_t outputs_through() const { return outputs_through_; }
  uint64_t event_id() const { return event_id_; }

  // Samples or events that arrived a second time and were dropped (a server replaying more
  // than asked); counted for the stream's statistics.
  int64_t duplicate_samples() const { return duplicate_samples_; }
  int64_t duplicate_events() const { return duplicate_events_; }

  // The first `count` samples removed from every array of an Outputs message; first_sequence
  // advanced by `count`.
  static void TrimFront(v1::Outputs* outputs, int64_t count);

 private:
  int64_t outputs_through_;
  uint64_t event_id_;
  int64_t duplicate_samples_ = 0;
  int64_t duplicate_events_ = 0;
};

}  // namespace hotfire::client

#endif  // HOTFIRE_CLIENT_DELIVERY_CURSOR_H_
