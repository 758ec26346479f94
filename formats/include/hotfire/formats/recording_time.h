// The time column of a CSV recording: its three forms, read into nanoseconds since the Unix
// epoch (or since any origin, for time_ns and time_s, which are taken as they are).
//
//   time_ns   integer nanoseconds ("1500000000").
//   time_s    decimal seconds: "[-]D+[.D{1,9}]" is converted exactly; other forms std::from_chars
//             accepts ("1e-3") go through a double rounded to the nearest ns. With a decimal
//             comma (a ';' file, csv_text.h) "12,5" is 12.5 s.
//   datetime  ISO 8601 "YYYY-MM-DD HH:MM:SS" ('T' or a space between date and time), an optional
//             fraction of 1 to 9 digits after '.' or ',', then an optional UTC offset: "Z",
//             "+HH:MM", "+HHMM" or "+HH" (or '-'). With an offset the time is that instant.
//             Without one it is local time of RecordingTimeParser's zone (an IANA name such as
//             "Europe/Paris", read from the system's tzdata through absl::LoadTimeZone), or UTC
//             when no zone was given: the parser then notes it once (assumed_utc()) so a reader
//             can warn. In a zone, a local time the clocks skipped (the spring-forward hour) is an
//             error; one they repeated (the autumn hour) is the earlier instant unless that would
//             not be after the previous sample, then the later one, so a recording that runs
//             through the change reads in order.
// Dates from 1677-09-21 to 2262-04-11 (int64 nanoseconds); anything else is "not a time".
//
// Value type; Parse touches only *this: thread-compatible.
#ifndef HOTFIRE_FORMATS_RECORDING_TIME_H_
#define HOTFIRE_FORMATS_RECORDING_TIME_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "absl/status/statusor.h"
#include "absl/time/time.h"

namespace hotfire::formats {

enum class TimeColumnKind { kNs, kSeconds, kDatetime };

// "time_ns", "time_s", "datetime"; nullopt for any other header name.
std::optional<TimeColumnKind> TimeColumnKindFromName(std::string_view name);

class RecordingTimeParser {
 public:
  // `timezone`: IANA name for datetimes without an offset, or empty (UTC, noted). An unknown
  // name is an InvalidArgumentError naming it.
  static absl::StatusOr<RecordingTimeParser> Create(TimeColumnKind kind, const std::string& timezone,
                                                    bool decimal_comma);

  // Parses `cell` into *ns. `previous_ns` (the previous sample's time, or nullopt for the first)
  // only chooses between the two instants of a repeated local time. On failure returns false and
  // sets *reason to what is wrong ("is not a date and time ...", "does not exist in Europe/Paris
  // ..."), to follow the quoted cell in a message.
  bool Parse(std::string_view cell, std::optional<int64_t> previous_ns, int64_t* ns, std::string* reason);

  // True once a datetime without an offset was read as UTC because no zone was given.
  bool assumed_utc() const { return assumed_utc_; }
  TimeColumnKind kind() const { return kind_; }

 private:
  RecordingTimeParser(TimeColumnKind kind, std::optional<absl::TimeZone> zone, std::string zone_name,
                      bool decimal_comma)
      : kind_(kind), zone_(std::move(zone)), zone_name_(std::move(zone_name)), decimal_comma_(decimal_comma) {}
  bool ParseDatetime(std::string_view cell, std::optional<int64_t> previous_ns, int64_t* ns, std::string* reason);

  TimeColumnKind kind_;
  std::optional<absl::TimeZone> zone_;  // nullopt: naive times are UTC
  std::string zone_name_;
  bool decimal_comma_;
  bool assumed_utc_ = false;
};

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_RECORDING_TIME_H_
