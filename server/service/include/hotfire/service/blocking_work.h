// BlockingWork: a few threads of its own that run work which must not run inside a gRPC
// reaction: work that blocks (the run archive's SQLite reads, docs/archive.md: a unary call that
// needs the archive hands its work here and finishes its reactor from this thread) or that is
// long (the slices of a large batch after the first, SampleStreamReactor; building a new
// session's engine, CreateSession).
//
// Bounded: at most `max_queued` pieces of work wait; Post refuses more (the caller answers
// RESOURCE_EXHAUSTED), so a burst of archive queries cannot grow memory without end.
//
// Thread-safe. The destructor runs what is queued, then joins the threads: a posted piece of
// work always runs (the calls it finishes are never left unanswered).
#ifndef HOTFIRE_SERVICE_BLOCKING_WORK_H_
#define HOTFIRE_SERVICE_BLOCKING_WORK_H_

#include <cstddef>
#include <deque>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "absl/synchronization/mutex.h"

namespace hotfire::service {

class BlockingWork {
 public:
  // `name` (at most 15 characters, as Linux keeps them) names the threads for ps, perf and gdb.
  BlockingWork(int threads, size_t max_queued, std::string name = "hotfire-work");
  ~BlockingWork();
  BlockingWork(const BlockingWork&) = delete;
  BlockingWork& operator=(const BlockingWork&) = delete;

  // Queues `work`; false (and `work` not run) when max_queued pieces already wait.
  bool Post(std::function<void()> work);

  size_t max_queued() const { return max_queued_; }

 private:
  void Loop();
  const size_t max_queued_;
  absl::Mutex mu_;
  std::deque<std::function<void()>> queue_ ABSL_GUARDED_BY(mu_);
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace hotfire::service

#endif  // HOTFIRE_SERVICE_BLOCKING_WORK_H_
