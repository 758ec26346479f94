#include "hotfire/service/blocking_work.h"

#include <pthread.h>

#include <utility>

namespace hotfire::service {

BlockingWork::BlockingWork(int threads, size_t max_queued, std::string name) : max_queued_(max_queued) {
  if (name.size() > 15) name.resize(15);  // pthread_setname_np's limit (16 bytes with the NUL)
  threads_.reserve(threads);
  for (int i = 0; i < threads; ++i) {
    threads_.emplace_back([this, name] {
      pthread_setname_np(pthread_self(), name.c_str());
      Loop();
    });
  }
}

BlockingWork::~BlockingWork() {
  {
    absl::MutexLock lock(&mu_);
    stop_ = true;
  }
  for (std::thread& thread : threads_) thread.join();
}

bool BlockingWork::Post(std::function<void()> work) {
  absl::MutexLock lock(&mu_);
  if (queue_.size() >= max_queued_) return false;
  queue_.push_back(std::move(work));
  return true;
}

void BlockingWork::Loop() {
  for (;;) {
    std::function<void()> work;
    {
      absl::MutexLock lock(&mu_);
      mu_.Await(absl::Condition(
          +[](BlockingWork* self) ABSL_NO_THREAD_SAFETY_ANALYSIS { return self->stop_ || !self->queue_.empty(); },
          this));
      if (queue_.empty()) return;  // stopping, and nothing left to run
      work = std::move(queue_.front());
      queue_.pop_front();
    }
    work();
  }
}

}  // namespace hotfire::service
