// Durations on the daemons' command lines: every one is a double number of seconds in a flag
// whose name ends in "_s" (--drain_timeout_s=1800), the convention of the `hotfire` tool
// (--keepalive_s). SecondsFlag checks such a value and turns it into an absl::Duration.
//
// Thread-safe: a pure function.
#ifndef HOTFIRE_CMDLINE_SECONDS_FLAG_H_
#define HOTFIRE_CMDLINE_SECONDS_FLAG_H_

#include <string_view>

#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace hotfire::cmdline {

enum class Infinity { kRefused, kAllowed };  // kAllowed: "inf" means never

// `seconds` as a Duration, or INVALID_ARGUMENT naming the flag, the range and the value
// ("--drain_timeout_s: must be a number of seconds >= 0, got -1"): NaN, below `min_seconds`,
// or infinite when refused. Abseil keeps a quarter of a nanosecond.
absl::StatusOr<absl::Duration> SecondsFlag(std::string_view flag, double seconds, double min_seconds,
                                           Infinity infinity = Infinity::kRefused);

}  // namespace hotfire::cmdline

#endif  // HOTFIRE_CMDLINE_SECONDS_FLAG_H_
