#include "hotfire/formats/recording_time.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/time/civil_time.h"
#include "hotfire/formats/csv_text.h"
#include "hotfire/formats/recording_reader.h"

namespace hotfire::formats {
namespace {

constexpr int64_t kNsPerSecond = 1'000'000'000;

bool AllDigits(std::string_view s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Fixed-width decimal digits, e.g. the "2020" of a date.
bool ParseDigits(std::string_view s, int64_t* value) {
  if (s.empty() || !AllDigits(s)) return false;
  return ParseCsvInt64(s, value);
}

// "0123" of a fraction -> nanoseconds (up to 9 digits).
bool ParseFractionNs(std::string_view digits, int64_t* ns) {
  if (digits.empty() || digits.size() > 9 || !AllDigits(digits)) return false;
  int64_t value = 0;
  for (size_t i = 0; i < 9; ++i) value = value * 10 + (i < digits.size() ? digits[i] - '0' : 0);
  *ns = value;
  return true;
}

// Decimal seconds -> ns. "[-]D+[.D{1,9}]" exactly; anything else from_chars accepts goes through
// a double rounded to the nearest nanosecond.
bool ParseSecondsNs(std::string_view cell, bool decimal_comma, int64_t* ns) {
  std::string_view s = cell;
  const bool negative = !s.empty() && s.front() == '-';
  if (negative) s.remove_prefix(1);
  const size_t dot = s.find_first_of(decimal_comma ? ".," : ".");
  const std::string_view whole = s.substr(0, dot);
  const std::string_view fraction = dot == std::string_view::npos ? "" : s.substr(dot + 1);
  int64_t seconds = 0;
  int64_t fraction_ns = 0;
  if (ParseDigits(whole, &seconds) && (dot == std::string_view::npos || ParseFractionNs(fraction, &fraction_ns))) {
    int64_t total = 0;
    if (__builtin_mul_overflow(seconds, kNsPerSecond, &total) ||
        __builtin_add_overflow(total, fraction_ns, &total)) {
      return false;
    }
    *ns = negative ? -total : total;
    return true;
  }
  double value = 0.0;
  const bool parsed = decimal_comma ? ParseCsvDecimal(cell, ';', &value) : ParseCsvDouble(cell, &value);
  if (!parsed || !std::isfinite(value)) return false;
  const double scaled = std::round(value * 1e9);
  if (!(std::abs(scaled) < 9.2e18)) return false;
  *ns = static_cast<int64_t>(scaled);
  return true;
}

// The UTC offset at the end of a datetime, in seconds east of UTC: "Z", "+HH:MM", "+HHMM", "+HH".
bool ParseOffset(std::string_view s, int64_t* offset_s) {
  if (s == "Z" || s == "z") {
    *offset_s = 0;
    return true;
  }
  if (s.size() < 3 || (s[0] != '+' && s[0] != '-')) return false;
  const int64_t sign = s[0] == '-' ? -1 : 1;
  std::string_view minutes_text;
  if (s.size() == 6 && s[3] == ':') {
    minutes_text = s.substr(4, 2);
  } else if (s.size() == 5) {
    minutes_text = s.substr(3, 2);
  } else if (s.size() != 3) {
    return false;
  }
  int64_t hours = 0, minutes = 0;
  if (!ParseDigits(s.substr(1, 2), &hours) || hours > 23) return false;
  if (!minutes_text.empty() && (!ParseDigits(minutes_text, &minutes) || minutes > 59)) return false;
  *offset_s = sign * (hours * 3600 + minutes * 60);
  return true;
}

// Seconds since the epoch + a fraction -> ns, false outside int64.
bool ToNs(int64_t seconds, int64_t fraction_ns, int64_t* ns) {
  int64_t total = 0;
  if (__builtin_mul_overflow(seconds, kNsPerSecond, &total) || __builtin_add_overflow(total, fraction_ns, &total)) {
    return false;  // outside 1677-09-21 .. 2262-04-11
  }
  *ns = total;
  return true;
}

constexpr std::string_view kDatetimeForm =
    "is not a date and time \"YYYY-MM-DD HH:MM:SS[.fraction][Z|+HH:MM]\"";

}  // namespace

std::optional<TimeColumnKind> TimeColumnKindFromName(std::string_view name) {
  if (name == "time_ns") return TimeColumnKind::kNs;
  if (name == "time_s") return TimeColumnKind::kSeconds;
  if (name == "datetime") return TimeColumnKind::kDatetime;
  return std::nullopt;
}

absl::StatusOr<RecordingTimeParser> RecordingTimeParser::Create(TimeColumnKind kind, const std::string& timezone,
                                                                bool decimal_comma) {
  std::optional<absl::TimeZone> zone;
  if (!timezone.empty()) {
    absl::TimeZone loaded;
    if (!absl::LoadTimeZone(timezone, &loaded)) {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown time zone '", QuoteForError(timezone),
                       "': give an IANA name such as Europe/Paris or UTC (from /usr/share/zoneinfo, Debian's tzdata)"));
    }
    zone = loaded;
  }
  return RecordingTimeParser(kind, std::move(zone), timezone, decimal_comma);
}

bool RecordingTimeParser::Parse(std::string_view cell, std::optional<int64_t> previous_ns, int64_t* ns,
                                std::string* reason) {
  switch (kind_) {
    case TimeColumnKind::kNs:
      if (ParseCsvInt64(cell, ns)) return true;
      *reason = "is not an integer number of nanoseconds";
      return false;
    case TimeColumnKind::kSeconds:
      if (ParseSecondsNs(cell, decimal_comma_, ns)) return true;
      *reason = "is not a number of seconds";
      return false;
    case TimeColumnKind::kDatetime:
      return ParseDatetime(cell, previous_ns, ns, reason);
  }
  *reason = "is not a time";
  return false;
}

bool RecordingTimeParser::ParseDatetime(std::string_view s, std::optional<int64_t> previous_ns, int64_t* ns,
                                        std::string* reason) {
  *reason = std::string(kDatetimeForm);
  if (s.size() < 19 || s[4] != '-' || s[7] != '-' || (s[10] != ' ' && s[10] != 'T') || s[13] != ':' ||
      s[16] != ':') {
    return false;
  }
  int64_t year = 0, month = 0, day = 0, hour = 0, minute = 0, second = 0, fraction_ns = 0;
  if (!ParseDigits(s.substr(0, 4), &year) || !ParseDigits(s.substr(5, 2), &month) ||
      !ParseDigits(s.substr(8, 2), &day) || !ParseDigits(s.substr(11, 2), &hour) ||
      !ParseDigits(s.substr(14, 2), &minute) || !ParseDigits(s.substr(17, 2), &second)) {
    return false;
  }
  std::string_view rest = s.substr(19);
  if (!rest.empty() && (rest[0] == '.' || rest[0] == ',')) {
    const size_t end = std::min(rest.find_first_not_of("0123456789", 1), rest.size());
    if (!ParseFractionNs(rest.substr(1, end - 1), &fraction_ns)) return false;
    rest.remove_prefix(end);
  }
  std::optional<int64_t> offset_s;
  if (!rest.empty()) {
    int64_t parsed = 0;
    if (!ParseOffset(rest, &parsed)) return false;
    offset_s = parsed;
  }
  const std::chrono::year_month_day date{std::chrono::year(static_cast<int>(year)),
                                         std::chrono::month(static_cast<unsigned>(month)),
                                         std::chrono::day(static_cast<unsigned>(day))};
  if (!date.ok() || hour > 23 || minute > 59 || second > 59) return false;
  const int64_t days = std::chrono::sys_days(date).time_since_epoch().count();
  const int64_t utc_seconds = days * 86400 + hour * 3600 + minute * 60 + second;  // as if in UTC

  if (offset_s.has_value() || !zone_.has_value()) {
    if (!offset_s.has_value()) assumed_utc_ = true;
    return ToNs(utc_seconds - offset_s.value_or(0), fraction_ns, ns);
  }
  const absl::CivilSecond civil(year, month, day, hour, minute, second);
  const absl::TimeZone::TimeInfo info = zone_->At(civil);
  if (info.kind == absl::TimeZone::TimeInfo::SKIPPED) {
    *reason = absl::StrCat("does not exist in ", zone_name_, ": the clocks moved forward over it");
    return false;
  }
  int64_t first = 0;
  if (!ToNs(absl::ToUnixSeconds(info.pre), fraction_ns, &first)) return false;
  if (info.kind == absl::TimeZone::TimeInfo::REPEATED && previous_ns.has_value() && first <= *previous_ns) {
    return ToNs(absl::ToUnixSeconds(info.post), fraction_ns, ns);
  }
  *ns = first;
  return true;
}

}  // namespace hotfire::formats
