// CollectingHandler: a StreamHandler that keeps what a run's stream delivered (every sample's
// outputs, decoded as the offline engine's rows, and every event), for the in-process tests of
// the client's runs (ReplayRun, KeptRun) to compare with the offline engine. Called by one
// streamer at a time; the accessors take its lock, so a test may poll them while the run goes on.
#ifndef HOTFIRE_TESTS_SERVICE_COLLECTING_HANDLER_H_
#define HOTFIRE_TESTS_SERVICE_COLLECTING_HANDLER_H_

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "gtest/gtest.h"
#include "hotfire/client/sample_streamer.h"
#include "hotfire/detector_output.h"
#include "hotfire/formats/outputs_proto.h"

namespace hotfire::service::testing {

class CollectingHandler final : public client::StreamHandler {
 public:
  explicit CollectingHandler(int detectors) : detectors_(detectors) {}

  void OnOutputs(const v1::Outputs& outputs) override {
    absl::StatusOr<std::vector<DetectorOutput>> rows = formats::OutputsFromProto(outputs, detectors_);
    ASSERT_TRUE(rows.ok()) << rows.status();
    absl::MutexLock lock(&mu_);
    for (int i = 0; i < outputs.t_ns_size(); ++i) sequences_.push_back(outputs.first_sequence() + i);
    rows_.insert(rows_.end(), rows->begin(), rows->end());
  }
  void OnEvent(const v1::AlarmEvent& event) override {
    absl::MutexLock lock(&mu_);
    events_.push_back(event);
  }
  void OnAttached(const v1::Attached&) override {
    absl::MutexLock lock(&mu_);
    ++attaches_;
  }

  std::vector<int64_t> sequences() const {
    absl::MutexLock lock(&mu_);
    return sequences_;
  }
  std::vector<DetectorOutput> rows() const {
    absl::MutexLock lock(&mu_);
    return rows_;
  }
  std::vector<v1::AlarmEvent> events() const {
    absl::MutexLock lock(&mu_);
    return events_;
  }
  int attaches() const {
    absl::MutexLock lock(&mu_);
    return attaches_;
  }

 private:
  const int detectors_;
  mutable absl::Mutex mu_;
  std::vector<int64_t> sequences_ ABSL_GUARDED_BY(mu_);
  std::vector<DetectorOutput> rows_ ABSL_GUARDED_BY(mu_);
  std::vector<v1::AlarmEvent> events_ ABSL_GUARDED_BY(mu_);
  int attaches_ ABSL_GUARDED_BY(mu_) = 0;
};

// The same doubles bit for bit (NaN equals NaN), the same flags and state.
inline bool SameRow(const DetectorOutput& a, const DetectorOutput& b) {
  auto bits = [](double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; };
  return bits(a.residual, b.residual) && bits(a.delta, b.delta) && bits(a.s1, b.s1) && bits(a.s2, b.s2) &&
         bits(a.estimate, b.estimate) && a.flag_s1 == b.flag_s1 && a.flag_s2 == b.flag_s2 && a.state == b.state;
}

}  // namespace hotfire::service::testing

#endif  // HOTFIRE_TESTS_SERVICE_COLLECTING_HANDLER_H_
