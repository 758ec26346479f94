#include "hotfire/server/batch_observer.h"

#include <cmath>
#include <memory>
#include <vector>

#include "gtest/gtest.h"

namespace hotfire::server {
namespace {

struct Heard {
  std::vector<BatchObservation> batches;
  std::vector<std::vector<DetectorBatchObservation>> detectors;  // copied: the span is the observer's
  std::vector<v1::BatchRejected::Reason> rejected;
  std::vector<bool> attaches;
  std::vector<v1::SessionState> closes;
};

class FakeObserver : public SessionObserver {
 public:
  explicit FakeObserver(Heard* heard) : heard_(heard) {}
  void OnBatch(const BatchObservation& batch) override {
    heard_->batches.push_back(batch);
    heard_->detectors.emplace_back(batch.detectors.begin(), batch.detectors.end());
  }
  void OnBatchRejected(v1::BatchRejected::Reason reason, int64_t) override { heard_->rejected.push_back(reason); }
  void OnAttach(bool resume) override { heard_->attaches.push_back(resume); }
  void OnClose(v1::SessionState state) override { heard_->closes.push_back(state); }

 private:
  Heard* heard_;
};

// Detector 0 an EKF, detector 1 an RLS with max_covariance 5.
RunConfig EkfAndRls() {
  RunConfig config;
  DetectorConfig ekf;
  ekf.kind = EkfResidualConfig{};
  DetectorConfig rls;
  RlsResidualConfig rls_kind;
  rls_kind.max_covariance = 5;
  rls.kind = rls_kind;
  config.detectors = {ekf, rls};
  return config;
}

DetectorOutput Out(DetectorState state, double delta, double nis, double covariance,
                   InputFault fault = InputFault::kNone) {
  DetectorOutput o;
  o.state = state;
  o.delta = delta;
  o.nis = nis;
  o.covariance = covariance;
  o.input_fault = fault;
  return o;
}

TEST(BatchObserverTest, ReportsOneObservationPerBatchComputedFromItsOutputs) {
  Heard heard;
  BatchObserver observer;
  observer.Set(std::make_unique<FakeObserver>(&heard), EkfAndRls());
  const double nan = std::nan("");
  // Two samples (rows) of two detectors.
  const std::vector<DetectorOutput> outputs = {
      Out(DetectorState::kMonitoring, 0.5, 2.0, nan),
      Out(DetectorState::kInputInvalid, nan, nan, 3, InputFault::kNotFinite),
      Out(DetectorState::kMonitoring, nan, 3.0, nan),
      Out(DetectorState::kMonitoring, 0, nan, 5),
  };
  AlarmEvent raised;
  raised.detector = 1;
  AlarmEvent cleared;
  cleared.detector = 0;
  cleared.kind = AlarmEvent::Kind::kCleared;
  const std::vector<AlarmEvent> events = {raised, cleared};
  observer.Begin();
  observer.Observe(outputs, events, 2, 1);
  observer.End(0.25);
  ASSERT_EQ(heard.batches.size(), 1u);
  EXPECT_EQ(heard.batches[0].samples_accepted, 2);
  EXPECT_EQ(heard.batches[0].duplicate_samples, 1);
  EXPECT_EQ(heard.batches[0].processing_seconds, 0.25);
  ASSERT_EQ(heard.detectors[0].size(), 2u);
  const DetectorBatchObservation& ekf = heard.detectors[0][0];
  EXPECT_EQ(ekf.nis_sum, 5.0);  // 2 + 3, both monitoring
  EXPECT_EQ(ekf.nis_samples, 2);
  EXPECT_EQ(ekf.last_state, DetectorState::kMonitoring);
  EXPECT_FALSE(ekf.delta_zero);  // the last delta is 0.5 (row 0; row 1 has none)
  EXPECT_FALSE(ekf.covariance_at_bound);
  EXPECT_EQ(ekf.alarms_raised, 0);  // a CLEARED is not counted
  const DetectorBatchObservation& rls = heard.detectors[0][1];
  EXPECT_EQ(rls.invalid_inputs[static_cast<size_t>(InputFault::kNotFinite)], 1);
  EXPECT_EQ(rls.invalid_inputs[0], 0);
  EXPECT_TRUE(rls.delta_zero);
  EXPECT_TRUE(rls.covariance_at_bound);  // 5 >= 5
  EXPECT_EQ(rls.nis_samples, 0);         // not an EKF
  EXPECT_EQ(rls.alarms_raised, 1);
}

TEST(BatchObserverTest, ReportsAResentBatchAndNothingForABatchNotObserved) {
  Heard heard;
  BatchObserver observer;
  observer.Set(std::make_unique<FakeObserver>(&heard), EkfAndRls());
  observer.Begin();
  observer.End(0.1);  // rejected or refused: nothing observed
  EXPECT_TRUE(heard.batches.empty());
  observer.Begin();
  observer.ObserveDuplicates(7);
  observer.End(0.1);
  ASSERT_EQ(heard.batches.size(), 1u);
  EXPECT_EQ(heard.batches[0].samples_accepted, 0);
  EXPECT_EQ(heard.batches[0].duplicate_samples, 7);
  EXPECT_TRUE(heard.detectors[0].empty());
}

TEST(BatchObserverTest, ForwardsRejectionsAttachesAndOneCloseThenNothing) {
  Heard heard;
  BatchObserver observer;
  observer.Set(std::make_unique<FakeObserver>(&heard), EkfAndRls());
  EXPECT_TRUE(observer.active());
  observer.OnBatchRejected(v1::BatchRejected::REASON_RAGGED, 3);
  observer.OnAttach(false);
  observer.OnAttach(true);
  observer.OnClose(v1::SESSION_STATE_EXPIRED);
  EXPECT_FALSE(observer.active());
  observer.OnClose(v1::SESSION_STATE_CLOSED);
  observer.OnAttach(true);
  EXPECT_EQ(heard.rejected, (std::vector<v1::BatchRejected::Reason>{v1::BatchRejected::REASON_RAGGED}));
  EXPECT_EQ(heard.attaches, (std::vector<bool>{false, true}));
  EXPECT_EQ(heard.closes, (std::vector<v1::SessionState>{v1::SESSION_STATE_EXPIRED}));
}

TEST(BatchObserverTest, DoesNothingWithoutAnObserver) {
  BatchObserver observer;
  EXPECT_FALSE(observer.active());
  observer.Begin();
  observer.ObserveDuplicates(1);
  observer.End(0);
  observer.OnClose(v1::SESSION_STATE_CLOSED);
}

}  // namespace
}  // namespace hotfire::server
