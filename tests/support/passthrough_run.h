// PassthroughRunRequest: the smallest run a server takes, for tests of the server's bookkeeping
// (registry, lifecycle, store) rather than of detection: one channel "r" (unit "1") and
// `detectors` passthrough detectors d0, d1, ... on it with a fixed delta of 1, so each is the
// CUSUM of Eq. 7 on r itself.
#ifndef HOTFIRE_TESTS_SUPPORT_PASSTHROUGH_RUN_H_
#define HOTFIRE_TESTS_SUPPORT_PASSTHROUGH_RUN_H_

#include <string>

#include "absl/strings/str_cat.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::testing {

inline v1::CreateSessionRequest PassthroughRunRequest(const std::string& run_id, int detectors = 1) {
  v1::CreateSessionRequest request;
  request.set_run_id(run_id);
  v1::Channel* channel = request.mutable_config()->add_channels();
  channel->set_name("r");
  channel->set_unit("1");
  for (int d = 0; d < detectors; ++d) {
    v1::Detector* detector = request.mutable_config()->add_detectors();
    detector->set_name(absl::StrCat("d", d));
    detector->mutable_passthrough()->set_channel("r");
    detector->mutable_delta()->set_method(v1::DELTA_METHOD_FIXED);
    detector->mutable_delta()->set_fixed_delta(1.0);
  }
  return request;
}

}  // namespace hotfire::testing

#endif  // HOTFIRE_TESTS_SUPPORT_PASSTHROUGH_RUN_H_
