#include "hotfire/client/state_names.h"

#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "gtest/gtest.h"

namespace hotfire::client {
namespace {

// The reference: the proto's own value name, its prefix cut and lower-cased.
std::string Expected(const std::string& proto_name, const std::string& prefix) {
  EXPECT_TRUE(absl::StartsWith(proto_name, prefix)) << proto_name;
  return absl::AsciiStrToLower(proto_name.substr(prefix.size()));
}

TEST(StateNamesTest, EveryDetectorStateIsItsProtoNameInLowerCase) {
  const auto* e = v1::DetectorStateProto_descriptor();
  for (int i = 0; i < e->value_count(); ++i) {
    const int v = e->value(i)->number();
    if (v == 0) continue;  // UNSPECIFIED
    EXPECT_EQ(DetectorStateName(v), Expected(e->value(i)->name(), "DETECTOR_STATE_"));
  }
  EXPECT_EQ(DetectorStateName(0), "unknown");
  EXPECT_EQ(DetectorStateName(999), "unknown");
  EXPECT_EQ(DetectorStateName(v1::DETECTOR_STATE_WARMING_UP), "warming_up");  // by hand, once
}

TEST(StateNamesTest, EverySessionStateIsItsProtoNameInLowerCase) {
  const auto* e = v1::SessionState_descriptor();
  for (int i = 0; i < e->value_count(); ++i) {
    const int v = e->value(i)->number();
    if (v == 0) continue;
    EXPECT_EQ(SessionStateName(static_cast<v1::SessionState>(v)), Expected(e->value(i)->name(), "SESSION_STATE_"));
  }
  EXPECT_EQ(SessionStateName(v1::SESSION_STATE_UNSPECIFIED), "unknown");
  EXPECT_EQ(SessionStateName(v1::SESSION_STATE_OPEN), "open");
}

TEST(StateNamesTest, EveryEventKindAndDirectionIsItsProtoNameInLowerCase) {
  const auto* kinds = v1::AlarmEvent::Kind_descriptor();
  for (int i = 0; i < kinds->value_count(); ++i) {
    const int v = kinds->value(i)->number();
    if (v == 0) continue;
    EXPECT_EQ(EventKindName(static_cast<v1::AlarmEvent::Kind>(v)), Expected(kinds->value(i)->name(), "KIND_"));
  }
  const auto* directions = v1::AlarmEvent::Direction_descriptor();
  for (int i = 0; i < directions->value_count(); ++i) {
    const int v = directions->value(i)->number();
    if (v == 0) continue;
    EXPECT_EQ(DirectionName(static_cast<v1::AlarmEvent::Direction>(v)),
              Expected(directions->value(i)->name(), "DIRECTION_"));
  }
  EXPECT_EQ(EventKindName(v1::AlarmEvent::KIND_RAISED), "raised");
  EXPECT_EQ(DirectionName(v1::AlarmEvent::DIRECTION_S2), "s2");
}

}  // namespace
}  // namespace hotfire::client
