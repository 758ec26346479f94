#include "hotfire/server/session_lifecycle.h"

#include <algorithm>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "gtest/gtest.h"
#include "support/passthrough_run.h"

namespace hotfire::server {
namespace {

const absl::Time kT0 = absl::FromUnixSeconds(1'700'000'000);

// Simulated time: a wait returns at once, the clock moved to its deadline, after `at` has run
// for the new time (where a test closes sessions, hurries the drain or stops the sweeps).
class FakeClock final : public Clock {
 public:
  absl::Time Now() override { return now_; }
  bool WaitUntil(absl::Time deadline, absl::Notification& wake) override {
    if (wake.HasBeenNotified()) return true;
    now_ = std::max(now_, deadline);
    waits.push_back(now_);
    if (at) at(now_);
    return wake.HasBeenNotified();
  }
  std::function<void(absl::Time)> at;
  std::vector<absl::Time> waits;

 private:
  absl::Time now_ = kT0;
};

v1::CreateSessionRequest Request(const std::string& run_id) { return hotfire::testing::PassthroughRunRequest(run_id); }

std::shared_ptr<Session> Open(SessionRegistry& registry, const std::string& run_id) {
  absl::StatusOr<SessionRegistry::CreateResult> created = registry.Create("acme", {}, Request(run_id), kT0);
  EXPECT_TRUE(created.ok()) << created.status();
  return created.ok() ? created->session : nullptr;
}

class NullStream final : public StreamSink {
 public:
  void Send(v1::StreamResponse) override {}
  void End(absl::Status) override {}
};

// A stream attached to `session` that has sent `samples` samples (times 1, 2, ... ns).
uint64_t AttachAndSend(Session& session, StreamSink& sink, int samples) {
  v1::Attach attach;
  attach.set_has_received_outputs(true);
  attach.set_received_outputs_through(-1);
  absl::StatusOr<uint64_t> attachment = session.Attach(attach, &sink, Caller{}, kT0);
  EXPECT_TRUE(attachment.ok()) << attachment.status();
  v1::SampleBatch batch;
  batch.set_first_sequence(0);
  v1::Column* column = batch.add_columns();
  column->set_channel("r");
  for (int i = 0; i < samples; ++i) {
    batch.add_t_ns(i + 1);
    column->add_values(0.5);
  }
  EXPECT_TRUE(session.ProcessBatch(*attachment, batch, kT0).ok());
  return *attachment;
}

// What the lifecycle told hotfired, in order.
struct Heard {
  std::vector<std::string> events;
  LifecycleEvents Events(FakeClock* clock) {
    LifecycleEvents e;
    e.readiness = [this](bool ready) { events.push_back(ready ? "ready" : "not ready"); };
    e.data_dir = [this](bool failing) { events.push_back(failing ? "data dir failing" : "data dir writable"); };
    e.swept = [this, clock](const Housekeeper::Pass& pass) {
      events.push_back(absl::StrCat("swept at +", absl::FormatDuration(clock->Now() - kT0), ", expired ",
                                    pass.expired.size()));
    };
    e.drain_started = [this](absl::Time deadline) {
      events.push_back(absl::StrCat("drain until +", absl::FormatDuration(deadline - kT0)));
    };
    return e;
  }
};

TEST(SessionLifecycleTest, SweepsEveryPeriodAndExpiresASessionOnceItsIdleTimeoutHasPassed) {
  RegistryOptions registry_options;
  registry_options.idle_timeout = absl::Seconds(30);
  SessionRegistry registry(registry_options, {});
  std::shared_ptr<Session> idle = Open(registry, "idle");
  FakeClock clock;
  Heard heard;
  LifecycleOptions options;
  options.sweep_period = absl::Seconds(10);
  SessionLifecycle lifecycle(&registry, nullptr, &clock, options, heard.Events(&clock));
  absl::Notification stop;
  clock.at = [&stop](absl::Time now) {
    if (now >= kT0 + absl::Seconds(50)) stop.Notify();
  };
  lifecycle.RunSweeps(stop);
  // Idle for exactly 30 s at +30 is not past the timeout; at +40 it is.
  EXPECT_EQ(heard.events, (std::vector<std::string>{"swept at +10s, expired 0", "swept at +20s, expired 0",
                                                    "swept at +30s, expired 0", "swept at +40s, expired 1"}));
  EXPECT_EQ(idle->state(), v1::SESSION_STATE_EXPIRED);
  EXPECT_EQ(idle->Summary().close_reason(), "idle for 40s");
}

TEST(SessionLifecycleTest, ReadinessFollowsTheDataDirectoryAndNeverReturnsOnceDraining) {
  SessionRegistry registry({}, {});
  FakeClock clock;
  Heard heard;
  bool failing = false;
  LifecycleOptions options;
  options.data_dir_failing = [&failing] { return failing; };
  SessionLifecycle lifecycle(&registry, nullptr, &clock, options, heard.Events(&clock));
  heard.events.clear();
  EXPECT_TRUE(lifecycle.ready());
  lifecycle.SweepOnce();
  failing = true;
  lifecycle.SweepOnce();
  EXPECT_FALSE(lifecycle.ready());
  failing = false;
  lifecycle.SweepOnce();
  failing = true;
  lifecycle.SweepOnce();
  const DrainReport report = lifecycle.Drain();  // nothing open: over at once
  EXPECT_EQ(report.end, DrainReport::End::kAllClosed);
  failing = false;
  lifecycle.SweepOnce();
  EXPECT_FALSE(lifecycle.ready());
  EXPECT_EQ(heard.events,
            (std::vector<std::string>{"swept at +0, expired 0", "data dir failing", "not ready",
                                      "swept at +0, expired 0", "data dir writable", "ready",
                                      "swept at +0, expired 0", "data dir failing", "not ready",
                                      "swept at +0, expired 0", "drain until +15m", "data dir writable",
                                      "swept at +0, expired 0"}));
}

TEST(SessionLifecycleTest, TheDrainEndsWhenTheLastRunClosesAndRefusesNewSessionsMeanwhile) {
  SessionRegistry registry({}, {});
  std::shared_ptr<Session> a = Open(registry, "a");
  std::shared_ptr<Session> b = Open(registry, "b");
  FakeClock clock;
  Heard heard;
  LifecycleOptions options;
  options.drain_timeout = absl::Seconds(60);
  options.drain_poll = absl::Seconds(1);
  SessionLifecycle lifecycle(&registry, nullptr, &clock, options, heard.Events(&clock));
  absl::Status refused;
  clock.at = [&](absl::Time now) {
    if (now == kT0 + absl::Seconds(1)) {
      refused = registry.Create("acme", {}, Request("c"), now).status();
      ASSERT_TRUE(registry.Close("acme", a->session_id(), "done", now).ok());
    }
    if (now == kT0 + absl::Seconds(3)) {
      ASSERT_TRUE(registry.Close("acme", b->session_id(), "done", now).ok());
    }
  };
  const DrainReport report = lifecycle.Drain();
  EXPECT_EQ(heard.events, (std::vector<std::string>{"not ready", "drain until +1m"}));
  EXPECT_EQ(refused, absl::UnavailableError("the server is draining; create the session elsewhere"));
  EXPECT_EQ(report.end, DrainReport::End::kAllClosed);
  EXPECT_EQ(report.deadline, kT0 + absl::Seconds(60));
  EXPECT_EQ(report.ended_at, kT0 + absl::Seconds(3));
  EXPECT_EQ(clock.waits.size(), 3u);  // +1, +2, +3: one poll each
  EXPECT_TRUE(report.unfinished.empty());
  EXPECT_EQ(a->state(), v1::SESSION_STATE_CLOSED);
  EXPECT_EQ(b->state(), v1::SESSION_STATE_CLOSED);
}

TEST(SessionLifecycleTest, AtTheDeadlineWhatIsStillOpenIsAbandonedAndReportedWithItsStream) {
  for (const bool keep : {false, true}) {
    SessionRegistry registry({}, {});
    std::shared_ptr<Session> streaming = Open(registry, "streaming");
    std::shared_ptr<Session> quiet = Open(registry, "quiet");
    NullStream stream;
    AttachAndSend(*streaming, stream, 3);
    FakeClock clock;
    Heard heard;
    LifecycleOptions options;
    options.drain_timeout = absl::Seconds(5);
    options.drain_poll = absl::Seconds(2);
    options.keep_open_sessions = keep;
    SessionLifecycle lifecycle(&registry, nullptr, &clock, options, heard.Events(&clock));
    const DrainReport report = lifecycle.Drain();
    EXPECT_EQ(report.end, DrainReport::End::kTimedOut);
    EXPECT_EQ(clock.waits, (std::vector<absl::Time>{kT0 + absl::Seconds(2), kT0 + absl::Seconds(4),
                                                    kT0 + absl::Seconds(5)}));
    EXPECT_EQ(report.ended_at, kT0 + absl::Seconds(5));
    ASSERT_EQ(report.unfinished.size(), 2u);
    const DrainReport::Unfinished& first = report.unfinished[0];  // in creation order
    EXPECT_EQ(first.tenant, "acme");
    EXPECT_EQ(first.session_id, streaming->session_id());
    EXPECT_EQ(first.run_id, "streaming");
    EXPECT_EQ(first.samples_processed, 3);
    EXPECT_EQ(first.alarms_raised, 0);
    EXPECT_TRUE(first.attached);
    EXPECT_EQ(report.unfinished[1].run_id, "quiet");
    EXPECT_FALSE(report.unfinished[1].attached);
    EXPECT_EQ(report.kept, keep);
    EXPECT_EQ(streaming->state(), v1::SESSION_STATE_ABANDONED);
    EXPECT_EQ(quiet->close_time(), kT0 + absl::Seconds(5));
  }
}

TEST(SessionLifecycleTest, HurryingEndsTheWaitAtOnceEvenBeforeTheDrainStarts) {
  {
    SessionRegistry registry({}, {});
    Open(registry, "open");
    FakeClock clock;
    LifecycleOptions options;  // 15 minutes to drain
    options.drain_poll = absl::Seconds(1);
    SessionLifecycle lifecycle(&registry, nullptr, &clock, options, {});
    clock.at = [&lifecycle](absl::Time now) {
      if (now == kT0 + absl::Seconds(2)) {
        lifecycle.Hurry();
        lifecycle.Hurry();  // a third SIGTERM: nothing more
      }
    };
    const DrainReport report = lifecycle.Drain();
    EXPECT_EQ(report.end, DrainReport::End::kHurried);
    EXPECT_EQ(report.ended_at, kT0 + absl::Seconds(2));
    EXPECT_EQ(report.deadline, kT0 + absl::Minutes(15));
    EXPECT_EQ(report.unfinished.size(), 1u);
  }
  {
    SessionRegistry registry({}, {});
    Open(registry, "open");
    FakeClock clock;
    SessionLifecycle lifecycle(&registry, nullptr, &clock, {}, {});
    lifecycle.Hurry();
    const DrainReport report = lifecycle.Drain();
    EXPECT_EQ(report.end, DrainReport::End::kHurried);
    EXPECT_TRUE(clock.waits.empty());
    EXPECT_EQ(report.ended_at, kT0);
    EXPECT_EQ(registry.open_sessions(), 0);
  }
}

TEST(SessionLifecycleTest, StopSweepingEndsTheThreadsLoopAndMayBeCalledTwice) {
  SessionRegistry registry({}, {});
  SystemClock clock;
  int sweeps = 0;
  LifecycleEvents events;
  events.swept = [&sweeps](const Housekeeper::Pass&) { ++sweeps; };
  LifecycleOptions options;
  options.sweep_period = absl::Hours(1);  // never reached: the stop ends the first wait
  SessionLifecycle lifecycle(&registry, nullptr, &clock, options, events);
  lifecycle.StartSweeping();
  lifecycle.StopSweeping();
  lifecycle.StopSweeping();
  EXPECT_EQ(sweeps, 0);
}

}  // namespace
}  // namespace hotfire::server
