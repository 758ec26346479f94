// Validation of a CreateSessionRequest against the server's SessionLimits, before anything is
// allocated for the session: the run id's form, the record's strings, the configuration's
// counts, RunConfigFromProto and every window (after seconds -> samples) against
// max_theta_samples.
//
// Errors name the field, the limit and the value. Strings are bounded as a matter of form
// (INVALID_ARGUMENT: "record.bench: 300 characters exceeds the limit of 256
// (max_string_length)"); counts and windows, which cost memory, as quotas (RESOURCE_EXHAUSTED:
// "detectors: 70 exceeds the limit of 64 (max_detectors)").
//
// Pure functions; thread-safe.
#ifndef HOTFIRE_SERVER_CREATE_REQUEST_VALIDATION_H_
#define HOTFIRE_SERVER_CREATE_REQUEST_VALIDATION_H_

#include <cstdint>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "hotfire/run_config.h"
#include "hotfire/server/session_limits.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::server {

// The core configuration of a valid request (its run_id filled from the request's when the
// configuration has none), or the first error found, in the order: run_id, record, channels,
// detectors, arming, RunConfigFromProto, windows. RunMonitor::Create is the caller's next step.
absl::StatusOr<RunConfig> ValidateCreateRequest(const v1::CreateSessionRequest& request, const SessionLimits& limits);

// OK when `value` has at most `limit` characters (bytes); else INVALID_ARGUMENT
// "<field>: <n> characters exceeds the limit of <limit> (<limit_name>)". For every string a
// client sends a session (the create's and the acknowledgement's).
absl::Status CheckStringLength(absl::string_view value, int32_t limit, absl::string_view field,
                               absl::string_view limit_name);

// OK when every window of `config` is at most `max_theta_samples` samples; else
// RESOURCE_EXHAUSTED naming the first window ("detectors[1].delta.theta: 300001 samples exceeds
// the limit of 300000 (max_theta_samples)").
absl::Status CheckWindows(const RunConfig& config, int64_t max_theta_samples);

}  // namespace hotfire::server

#endif  // HOTFIRE_SERVER_CREATE_REQUEST_VALIDATION_H_
