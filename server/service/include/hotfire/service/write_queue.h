// WriteQueue: the outbound half of a gRPC callback reactor that keeps one write in flight (gRPC
// allows one outstanding StartWrite per stream) and queues the rest, in order.
//
// It only keeps the state; the reactor does the calls. Each method says what the reactor must
// do once it has released its mutex: start a write of in_flight(), or call Finish(status). The
// queue itself is not bounded here: the bench stream stops reading at its bound (backpressure)
// and the session decimates or drops a watcher whose queue grows, both reading queued().
//
// Not thread-safe: the reactor's mutex guards it (so that decisions reading queued() together
// with the reactor's own state, such as pausing reads, are made under one lock).
#ifndef HOTFIRE_SERVICE_WRITE_QUEUE_H_
#define HOTFIRE_SERVICE_WRITE_QUEUE_H_

#include <cstddef>
#include <deque>
#include <utility>

#include "grpcpp/support/status.h"

namespace hotfire::service {

template <typename Message>
class WriteQueue {
 public:
  // What to do after a write completed.
  struct AfterWrite {
    bool start_write = false;  // StartWrite(in_flight())
    bool finish = false;       // Finish(status)
    grpc::Status status;
  };

  // Takes a message. Returns true if nothing was in flight: the reactor must then
  // StartWrite(in_flight()). Once a finish is requested, messages are dropped (false).
  bool Push(Message message) {
    if (finish_requested_) return false;
    if (writing_) {
      queue_.push_back(std::move(message));
      return false;
    }
    in_flight_ = std::move(message);
    writing_ = true;
    return true;
  }

  // The write of in_flight() completed. `ok` false means the stream broke: what is queued is
  // dropped and, unless a finish was already requested, the stream finishes with `broken`.
  AfterWrite WriteDone(bool ok, const grpc::Status& broken) {
    AfterWrite next;
    writing_ = false;
    if (!ok) {
      queue_.clear();
      if (!finish_requested_) {
        finish_requested_ = true;
        finish_status_ = broken;
      }
    } else if (!queue_.empty()) {
      in_flight_ = std::move(queue_.front());
      queue_.pop_front();
      writing_ = next.start_write = true;
    }
    if (finish_requested_ && !writing_ && !finish_called_) {
      finish_called_ = next.finish = true;
      next.status = finish_status_;
    }
    return next;
  }

  // Ends the stream with `status` once what is queued is written, after dropping all but the
  // newest `keep` queued messages (0: drop them all; the one in flight is never taken back).
  // Returns true if the reactor must call Finish(status) now (nothing is in flight). Only the
  // first request counts; later ones return false.
  bool RequestFinish(grpc::Status status, size_t keep) {
    if (finish_requested_) return false;
    finish_requested_ = true;
    finish_status_ = std::move(status);
    while (queue_.size() > keep) queue_.pop_front();
    if (writing_ || finish_called_) return false;
    finish_called_ = true;
    return true;
  }
  static constexpr size_t kKeepAll = static_cast<size_t>(-1);

  Message* in_flight() { return &in_flight_; }
  size_t queued() const { return queue_.size(); }  // waiting behind the one in flight
  bool finish_requested() const { return finish_requested_; }
  const grpc::Status& finish_status() const { return finish_status_; }

 private:
  std::deque<Message> queue_;
  Message in_flight_{};
  bool writing_ = false;
  bool finish_requested_ = false;
  bool finish_called_ = false;
  grpc::Status finish_status_;
};

}  // namespace hotfire::service

#endif  // HOTFIRE_SERVICE_WRITE_QUEUE_H_
