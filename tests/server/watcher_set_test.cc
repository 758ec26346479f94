#include "hotfire/server/watcher_set.h"

#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "gtest/gtest.h"
#include "hotfire/server/session.h"

namespace hotfire::server {
namespace {

class FakeWatchSink : public WatchSink {
 public:
  void Send(v1::WatchResponse response) override { sent.push_back(std::move(response)); }
  size_t Queued() const override { return queued; }
  void End(absl::Status status) override { ended = std::move(status); }

  std::vector<v1::WatchResponse> sent;
  size_t queued = 0;
  std::optional<absl::Status> ended;
};

SessionLimits Limits() {
  SessionLimits limits;
  limits.watch_queue_decimate = 2;
  limits.watch_queue_drop = 4;
  limits.max_watchers_per_session = 2;
  limits.max_watch_points_per_second = 100;
  return limits;
}

v1::WatchRequest Request(double points_per_second) {
  v1::WatchRequest request;
  request.set_max_points_per_second(points_per_second);
  return request;
}

v1::WatchResponse Event(uint64_t id) {
  v1::WatchResponse response;
  response.mutable_event()->set_id(id);
  return response;
}

// 1 kHz, one detector, one channel.
constexpr double kRate = 1000;

TEST(WatcherSetTest, RefusesBadRequestsAndTooManyWatchers) {
  WatcherSet set("s-1", Limits(), kRate, 1, 1);
  FakeWatchSink sink;
  EXPECT_EQ(set.Add(Request(200), &sink).status(),
            absl::InvalidArgumentError("max_points_per_second: must be in [0, 100], got 200"));
  v1::WatchRequest history = Request(10);
  history.set_history_s(-1);
  EXPECT_EQ(set.Add(history, &sink).status(), absl::InvalidArgumentError("history_s: must be finite and >= 0, got -1"));
  EXPECT_EQ(*set.Add(Request(10), &sink), 1u);
  EXPECT_EQ(*set.Add(Request(0), &sink), 2u);
  EXPECT_EQ(
      set.Add(Request(10), &sink).status(),
      absl::ResourceExhaustedError("watchers: session s-1 has 2 watchers, the limit is 2 (max_watchers_per_session)"));
  set.Remove(1);
  EXPECT_EQ(set.size(), 1u);
  EXPECT_EQ(*set.Add(Request(10), &sink), 3u);  // ids are not reused
  EXPECT_TRUE(sink.sent.empty());
}

TEST(WatcherSetTest, HalvesTheRateOfASlowWatcherOncePerBatchThenDropsIt) {
  WatcherSet set("s-1", Limits(), kRate, 1, 1);
  FakeWatchSink sink;
  const uint64_t id = *set.Add(Request(100), &sink);  // 10 samples a point
  sink.queued = 3;                                    // past watch_queue_decimate = 2
  set.Send(id, Event(1));
  ASSERT_EQ(sink.sent.size(), 2u);
  EXPECT_EQ(sink.sent[0].event().id(), 1u);
  EXPECT_EQ(sink.sent[1].notice().kind(), v1::WatchNotice::KIND_DECIMATED);
  EXPECT_EQ(sink.sent[1].notice().rate(), 50);  // 1000 / 20
  EXPECT_EQ(sink.sent[1].notice().message(),
            "watcher fell behind: 3 messages queued; points per second lowered to 50 (20 samples per point)");
  set.Send(id, Event(2));  // the same batch: no second halving
  EXPECT_EQ(sink.sent.size(), 3u);
  set.BeginBatch();
  set.SendToAll(Event(3));
  ASSERT_EQ(sink.sent.size(), 5u);
  EXPECT_EQ(sink.sent[4].notice().rate(), 25);  // 1000 / 40

  sink.queued = 5;  // past watch_queue_drop = 4
  set.Send(id, Event(4));
  ASSERT_EQ(sink.sent.size(), 7u);
  EXPECT_EQ(sink.sent[6].notice().kind(), v1::WatchNotice::KIND_DROPPED);
  EXPECT_EQ(sink.sent[6].notice().message(), "watcher fell behind: 5 messages queued (limit watch_queue_drop=4)");
  ASSERT_TRUE(sink.ended.has_value());
  EXPECT_EQ(*sink.ended, absl::ResourceExhaustedError("watcher fell behind: 5 messages queued"));
  set.Send(id, Event(5));  // dropped: hears nothing more
  EXPECT_EQ(sink.sent.size(), 7u);
  EXPECT_EQ(set.size(), 1u);
  set.RemoveDropped();
  EXPECT_TRUE(set.empty());
}

TEST(WatcherSetTest, StopsHalvingAtAboutAPointPerSecond) {
  WatcherSet set("s-1", Limits(), 4, 1, 1);  // 4 Hz: at most 4 samples a point
  FakeWatchSink sink;
  const uint64_t id = *set.Add(Request(4), &sink);  // 1 sample a point
  sink.queued = 3;
  for (int batch = 0; batch < 4; ++batch) {
    set.BeginBatch();
    set.Send(id, Event(batch + 1));
  }
  int decimated = 0;
  for (const v1::WatchResponse& r : sink.sent) decimated += r.notice().kind() == v1::WatchNotice::KIND_DECIMATED;
  EXPECT_EQ(decimated, 2);  // 1 -> 2 -> 4 samples a point, then no further
}

TEST(WatcherSetTest, SendsCompleteBucketsThenChangesAndFlushesAtClose) {
  WatcherSet set("s-1", Limits(), kRate, 1, 1);
  FakeWatchSink every;
  ASSERT_TRUE(set.Add(Request(0), &every).ok());  // every sample a point
  DetectorOutput row[1];
  const double inputs[1] = {1.5};
  set.AddSample(0, 1'000'000, row, inputs);
  set.AddSample(1, 2'000'000, row, inputs);
  v1::DetectorChanges changes;
  changes.add_changes();
  set.SendComplete(2, &changes);
  // The two one-sample buckets (in one or more messages), then the changes.
  ASSERT_GE(every.sent.size(), 2u);
  std::vector<int64_t> starts;
  for (size_t i = 0; i + 1 < every.sent.size(); ++i) {
    ASSERT_TRUE(every.sent[i].has_outputs());
    for (int64_t t : every.sent[i].outputs().t_start_ns()) starts.push_back(t);
  }
  EXPECT_EQ(starts, (std::vector<int64_t>{1'000'000, 2'000'000}));
  EXPECT_TRUE(every.sent.back().has_changes());

  const size_t before_close = every.sent.size();
  v1::Session snapshot;
  snapshot.set_session_id("s-1");
  set.CloseAll(snapshot, "session s-1 SESSION_STATE_CLOSED");
  ASSERT_EQ(every.sent.size(), before_close + 2);  // no open bucket left: the session, the notice
  EXPECT_EQ(every.sent[before_close].session().session_id(), "s-1");
  EXPECT_EQ(every.sent[before_close + 1].notice().kind(), v1::WatchNotice::KIND_SESSION_CLOSED);
  EXPECT_EQ(every.sent[before_close + 1].notice().message(), "session s-1 SESSION_STATE_CLOSED");
  ASSERT_TRUE(every.ended.has_value());
  EXPECT_TRUE(every.ended->ok());
  EXPECT_TRUE(set.empty());
}

}  // namespace
}  // namespace hotfire::server
