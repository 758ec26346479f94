// Conversion between the protobuf run configuration (proto/hotfire/v1/run_config.proto), which
// people write as JSON and the service carries, and the plain structs the core consumes
// (core/include/hotfire/run_config.h).
//
// RunConfigFromProto resolves what the structs do not have: Window lengths given in seconds become
// round(seconds * sample_rate_hz) samples, times in seconds become int64 ns (rounded to the
// nearest), absent `optional` fields and UNSPECIFIED enums take the core defaults, absent redline
// limits become NaN. It checks structure only: required names present, a detector kind set, a
// Window set when present, seconds convertible and meeting the window's minimum, enum values
// known. Ranges are validated by the core (RunMonitor::Create) with the same field paths. Every
// error is InvalidArgumentError naming the field path, e.g.
//   "detectors[1].delta.theta: 0.001 s at 1000 Hz is 1 sample, must be >= 2".
//
// This header exposes protobuf types: link hotfire::proto. Files and JSON text need only
// run_config_json.h. Thread-compatible functions.
#ifndef HOTFIRE_FORMATS_RUN_CONFIG_PROTO_H_
#define HOTFIRE_FORMATS_RUN_CONFIG_PROTO_H_

#include "absl/status/statusor.h"
#include "hotfire/run_config.h"
#include "hotfire/v1/run_config.pb.h"

namespace hotfire::formats {

absl::StatusOr<RunConfig> RunConfigFromProto(const hotfire::v1::RunConfig& proto);

// The inverse, for printing the effective configuration and for round trips: every optional field
// set explicitly, windows in samples, times in seconds (ns / 1e9, which converts back to the same
// ns below 2^51 ns, about 26 days; epoch-based times may move by a few hundred ns), NaN redline
// limits left absent. RunConfigFromProto(RunConfigToProto(c)) gives c back for such times.
hotfire::v1::RunConfig RunConfigToProto(const RunConfig& config);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_RUN_CONFIG_PROTO_H_
