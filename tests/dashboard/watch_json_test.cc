#include "hotfire/dashboard/watch_json.h"

#include <limits>

#include "gtest/gtest.h"

namespace hotfire::dashboard {
namespace {

using formats::JsonWriter;

TEST(WatchJsonTest, RelativeSecondsKeepNanosecondsAtEpochClocks) {
  const int64_t t0 = 1'700'000'000'123'456'789;
  EXPECT_EQ(RelativeSeconds(t0 + 37'000'000'001, t0), 37.000000001);
  EXPECT_EQ(RelativeSeconds(t0 - 500'000'000, t0), -0.5);
  EXPECT_EQ(RelativeSeconds(0, 0), 0.0);
}

TEST(WatchJsonTest, OutputsCarryEnvelopesRelativeToT0WithNaNAsNull) {
  v1::WatchResponse r;
  v1::DecimatedOutputs* o = r.mutable_outputs();
  o->set_first_sequence(40);
  o->add_t_start_ns(2'040'000'000);
  o->add_t_end_ns(2'059'000'000);
  o->add_samples(20);
  v1::DecimatedDetector* d = o->add_detectors();
  d->mutable_residual()->add_min(-1.5);
  d->mutable_residual()->add_max(2.25);
  d->mutable_delta()->add_min(3);
  d->mutable_delta()->add_max(3.5);
  d->mutable_s1()->add_min(0);
  d->mutable_s1()->add_max(7);
  d->mutable_s2()->add_min(0);
  d->mutable_s2()->add_max(std::numeric_limits<double>::quiet_NaN());
  d->add_flags(v1::FLAG_BIT_S1);
  d->add_state(v1::DETECTOR_STATE_MONITORING);
  v1::Envelope* in = o->add_inputs();
  in->add_min(5e6);
  in->add_max(5.1e6);
  EXPECT_EQ(WatchEventType(r), "outputs");
  EXPECT_EQ(WatchResponseJson(r, 0, 2'000'000'000),
            R"({"first_sequence":40,"t_start":[0.04],"t_end":[0.059],"samples":[20],)"
            R"("detectors":[{"residual_min":[-1.5],"residual_max":[2.25],"delta":[3.5],"s1":[7],"s2":[null],)"
            R"("flags":[1],"state":["monitoring"]}],"inputs":[{"min":[5000000],"max":[5100000]}]})");
}

TEST(WatchJsonTest, ChangesAreExactWithStateNames) {
  v1::WatchResponse r;
  r.mutable_changes()->set_first_sequence(0);
  r.mutable_changes()->set_last_sequence(49);
  v1::DetectorChange* c = r.mutable_changes()->add_changes();
  c->set_sequence(12);
  c->set_t_ns(1'012'000'000);
  c->set_detector(3);
  c->set_flags(v1::FLAG_BIT_S2);
  c->set_state(v1::DETECTOR_STATE_DISARMED);
  EXPECT_EQ(WatchEventType(r), "changes");
  EXPECT_EQ(WatchResponseJson(r, 0, 1'000'000'000),
            R"({"first_sequence":0,"last_sequence":49,"changes":[{"sequence":12,"t":0.012,"detector":3,"flags":2,"state":"disarmed"}]})");
}

TEST(WatchJsonTest, AlarmEventNamesKindDirectionAndWallClock) {
  v1::WatchResponse r;
  v1::AlarmEvent* e = r.mutable_event();
  e->set_id(4);
  e->set_kind(v1::AlarmEvent::KIND_ACKNOWLEDGED);
  e->set_detector(1);
  e->set_detector_name("ekf_p_out");
  e->set_direction(v1::AlarmEvent::DIRECTION_S2);
  e->set_flag("p_out_above_model");
  e->set_start_ns(38'500'000'000);
  e->set_end_ns(38'500'000'000);
  e->set_decided_ns(40'000'000'000);
  e->set_episode_event_id(2);
  e->set_acknowledged_by("A. Conductor");
  e->mutable_time()->set_seconds(1'700'000'000);
  e->mutable_time()->set_nanos(250'000'000);
  EXPECT_EQ(WatchEventType(r), "alarm");
  EXPECT_EQ(WatchResponseJson(r, 0, 0),
            R"({"id":4,"kind":"acknowledged","detector":1,"detector_name":"ekf_p_out","direction":"s2",)"
            R"("flag":"p_out_above_model","start":38.5,"end":38.5,"decided":40,"episode_event_id":2,)"
            R"("acknowledged_by":"A. Conductor","note":"","time":"2023-11-14T22:13:20.250Z"})");
}

TEST(WatchJsonTest, SessionDetailsGiveLambdaPerDetectorAndNoneForRedlines) {
  v1::Session s;
  s.set_session_id("s-1");
  s.set_state(v1::SESSION_STATE_OPEN);
  s.mutable_config()->add_channels()->set_name("p_out");
  s.mutable_config()->mutable_channels(0)->set_unit("Pa");
  s.mutable_config()->add_detectors()->mutable_cusum()->set_threshold_factor(3);
  s.mutable_config()->add_detectors();  // no cusum: the default 2
  s.mutable_config()->add_detectors();
  for (const char* kind : {"ekf", "signal", "redline"}) {
    v1::DetectorInfo* d = s.add_detectors();
    d->set_name(kind);
    d->set_kind(kind);
  }
  JsonWriter json;
  WriteSessionJson(s, 1, /*details=*/true, json);
  const std::string text = json.str();
  EXPECT_NE(text.find(R"("backend":1,"session_id":"s-1")"), std::string::npos) << text;
  EXPECT_NE(text.find(R"("state":"open")"), std::string::npos) << text;
  EXPECT_NE(text.find(R"("channels":[{"name":"p_out","unit":"Pa"}])"), std::string::npos) << text;
  EXPECT_NE(text.find(R"("name":"ekf","kind":"ekf","s1_flag":"","s2_flag":"","residual_unit":"","evidence":"","s1_meaning":"","s2_meaning":"","threshold_factor":3})"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find(R"("name":"signal","kind":"signal","s1_flag":"","s2_flag":"","residual_unit":"","evidence":"","s1_meaning":"","s2_meaning":"","threshold_factor":2})"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find(R"("kind":"redline","s1_flag":"","s2_flag":"","residual_unit":"","evidence":"","s1_meaning":"","s2_meaning":"","threshold_factor":null})"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find(R"("t0_utc":null)"), std::string::npos) << text;
}

// The page draws a redline's limits on the channel's input chart (channel unit) and on the
// redline's residual chart (SI). Expected SI values by hand: 48 bar = 4.8e6 Pa; a gauge 2 bar
// with ambient 100000 Pa = 300000 Pa absolute.
TEST(WatchJsonTest, SessionDetailsGiveRedlineLimitsInChannelUnitAndSi) {
  v1::Session s;
  v1::RunConfig* config = s.mutable_config();
  config->set_ambient_pressure_pa(100000);
  v1::Channel* p_out = config->add_channels();
  p_out->set_name("p_out");
  p_out->set_unit("bar");
  v1::Channel* p_feed = config->add_channels();
  p_feed->set_name("p_feed");
  p_feed->set_unit("bar");
  p_feed->set_gauge(true);
  v1::Detector* both = config->add_detectors();
  both->set_name("p_out_redline");
  both->mutable_redline()->set_channel("p_out");
  both->mutable_redline()->set_low(48);
  both->mutable_redline()->set_high(52.5);
  v1::Detector* low_only = config->add_detectors();
  low_only->set_name("p_feed_low");
  low_only->mutable_redline()->set_channel("p_feed");
  low_only->mutable_redline()->set_low(2);
  for (const v1::Detector& d : config->detectors()) {
    v1::DetectorInfo* info = s.add_detectors();
    info->set_name(d.name());
    info->set_kind("redline");
  }
  JsonWriter json;
  WriteSessionJson(s, 0, /*details=*/true, json);
  const std::string text = json.str();
  EXPECT_NE(text.find(R"("threshold_factor":null,"limits":{"channel":"p_out","low":48,"high":52.5,"low_si":4800000,"high_si":5250000}})"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find(R"("threshold_factor":null,"limits":{"channel":"p_feed","low":2,"high":null,"low_si":300000,"high_si":null}})"),
            std::string::npos)
      << text;
}

// A configuration this dashboard cannot convert (here a unit it does not know, as from a newer
// hotfired) still shows the limits as configured; only the SI values are unknown.
TEST(WatchJsonTest, RedlineLimitsWithoutSiWhenTheUnitIsUnknown) {
  v1::Session s;
  v1::Channel* c = s.mutable_config()->add_channels();
  c->set_name("p_out");
  c->set_unit("inHg");
  v1::Detector* d = s.mutable_config()->add_detectors();
  d->set_name("p_out_redline");
  d->mutable_redline()->set_channel("p_out");
  d->mutable_redline()->set_high(30);
  s.add_detectors()->set_kind("redline");
  JsonWriter json;
  WriteSessionJson(s, 0, /*details=*/true, json);
  EXPECT_NE(json.str().find(R"("limits":{"channel":"p_out","low":null,"high":30,"low_si":null,"high_si":null})"), std::string::npos)
      << json.str();
}

TEST(WatchJsonTest, OnlyRedlinesCarryLimits) {
  v1::Session s;
  s.mutable_config()->add_channels()->set_name("p_out");
  s.mutable_config()->mutable_channels(0)->set_unit("Pa");
  v1::Detector* d = s.mutable_config()->add_detectors();
  d->set_name("p_out_cusum");
  d->mutable_signal()->set_channel("p_out");
  s.add_detectors()->set_kind("signal");
  JsonWriter json;
  WriteSessionJson(s, 0, /*details=*/true, json);
  EXPECT_EQ(json.str().find("limits"), std::string::npos) << json.str();
}

TEST(WatchJsonTest, SessionSaysWhetherItCameFromTheRunArchive) {
  v1::Session s;
  s.set_session_id("s-9");
  s.set_state(v1::SESSION_STATE_CLOSED);
  for (bool archived : {false, true}) {
    s.set_archived(archived);
    JsonWriter json;
    WriteSessionJson(s, 0, /*details=*/false, json);
    const std::string expected = archived ? R"("state":"closed","archived":true,)" : R"("state":"closed","archived":false,)";
    EXPECT_NE(json.str().find(expected), std::string::npos) << json.str();
  }
}

}  // namespace
}  // namespace hotfire::dashboard
