// DelayedCalls: runs callbacks after a delay on one thread of its own, for the reactors' timed
// work (the sample-rate quota resuming a paused read). A callback must not block.
//
// Thread-safe. The destructor stops the thread; callbacks not yet due are dropped.
#ifndef HOTFIRE_SERVICE_DELAYED_CALLS_H_
#define HOTFIRE_SERVICE_DELAYED_CALLS_H_

#include <cstdint>
#include <functional>
#include <map>
#include <thread>
#include <utility>

#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace hotfire::service {

class DelayedCalls {
 public:
  DelayedCalls();
  ~DelayedCalls();
  DelayedCalls(const DelayedCalls&) = delete;
  DelayedCalls& operator=(const DelayedCalls&) = delete;

  void RunAt(absl::Time when, std::function<void()> fn);

 private:
  void Loop();
  absl::Mutex mu_;
  std::multimap<absl::Time, std::function<void()>> due_ ABSL_GUARDED_BY(mu_);
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace hotfire::service

#endif  // HOTFIRE_SERVICE_DELAYED_CALLS_H_
