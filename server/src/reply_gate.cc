#include "hotfire/server/reply_gate.h"

#include <algorithm>
#include <utility>

namespace hotfire::server {

void ReplyGate::Start(uint64_t appended) {
  appended_ = appended;
  durable_ = appended;
  held_.clear();
}

bool ReplyGate::Hold(v1::StreamResponse response) {
  held_.push_back(Held{appended_, std::move(response)});
  return held_.size() > kMaxHeld;
}

void ReplyGate::Release(uint64_t through, const std::function<void(v1::StreamResponse)>& send) {
  durable_ = std::max(durable_, through);
  while (!held_.empty() && held_.front().through <= durable_) {
    send(std::move(held_.front().response));
    held_.pop_front();
  }
}

}  // namespace hotfire::server
