#include "hotfire/formats/recording_csv.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "hotfire/formats/csv_text.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::formats {
namespace {

constexpr int64_t kNsPerSecond = 1'000'000'000;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

enum class TimeColumn { kNs, kSeconds, kDatetime };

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
bool ParseSecondsNs(std::string_view cell, int64_t* ns) {
  std::string_view s = cell;
  const bool negative = !s.empty() && s.front() == '-';
  if (negative) s.remove_prefix(1);
  const size_t dot = s.find('.');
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
  if (!ParseCsvDouble(cell, &value) || !std::isfinite(value)) return false;
  const double scaled = std::round(value * 1e9);
  if (!(std::abs(scaled) < 9.2e18)) return false;
  *ns = static_cast<int64_t>(scaled);
  return true;
}

// "YYYY-MM-DD HH:MM:SS[.f{1,9}][Z]" (or 'T' between date and time), UTC -> ns since the epoch.
bool ParseDatetimeNs(std::string_view cell, int64_t* ns) {
  std::string_view s = cell;
  if (!s.empty() && s.back() == 'Z') s.remove_suffix(1);
  if (s.size() < 19 || s[4] != '-' || s[7] != '-' || (s[10] != ' ' && s[10] != 'T') ||
      s[13] != ':' || s[16] != ':') {
    return false;
  }
  int64_t year = 0, month = 0, day = 0, hour = 0, minute = 0, second = 0, fraction_ns = 0;
  if (!ParseDigits(s.substr(0, 4), &year) || !ParseDigits(s.substr(5, 2), &month) ||
      !ParseDigits(s.substr(8, 2), &day) || !ParseDigits(s.substr(11, 2), &hour) ||
      !ParseDigits(s.substr(14, 2), &minute) || !ParseDigits(s.substr(17, 2), &second)) {
    return false;
  }
  if (s.size() > 19 && (s[19] != '.' || !ParseFractionNs(s.substr(20), &fraction_ns))) return false;
  const std::chrono::year_month_day date{std::chrono::year(static_cast<int>(year)),
                                         std::chrono::month(static_cast<unsigned>(month)),
                                         std::chrono::day(static_cast<unsigned>(day))};
  if (!date.ok() || hour > 23 || minute > 59 || second > 59) return false;
  const int64_t days = std::chrono::sys_days(date).time_since_epoch().count();
  const int64_t seconds_of_day = hour * 3600 + minute * 60 + second;
  int64_t total = 0;
  if (__builtin_mul_overflow(days, int64_t{86400} * kNsPerSecond, &total) ||
      __builtin_add_overflow(total, seconds_of_day * kNsPerSecond + fraction_ns, &total)) {
    return false;  // outside 1677-09-21 .. 2262-04-11
  }
  *ns = total;
  return true;
}

bool ParseTime(TimeColumn kind, std::string_view cell, int64_t* ns) {
  switch (kind) {
    case TimeColumn::kNs: return ParseCsvInt64(cell, ns);
    case TimeColumn::kSeconds: return ParseSecondsNs(cell, ns);
    case TimeColumn::kDatetime: return ParseDatetimeNs(cell, ns);
  }
  return false;
}

std::string_view TimeFormatName(TimeColumn kind) {
  switch (kind) {
    case TimeColumn::kNs: return "an integer number of nanoseconds";
    case TimeColumn::kSeconds: return "a number of seconds";
    case TimeColumn::kDatetime: return "a date and time \"YYYY-MM-DD HH:MM:SS[.fraction]\"";
  }
  return "a time";
}

absl::Status ValidateForWriting(const Recording& recording) {
  if (recording.columns.size() != recording.channel_names.size()) {
    return absl::InvalidArgumentError(absl::StrCat("recording: ", recording.channel_names.size(),
                                                   " channel names but ", recording.columns.size(),
                                                   " columns"));
  }
  std::map<std::string_view, size_t> seen = {{"time_ns", 0}};
  for (size_t c = 0; c < recording.channel_names.size(); ++c) {
    const std::string& name = recording.channel_names[c];
    if (name.empty() || !IsWritableCsvCell(name)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "recording: channel_names[", c, "]: '", name,
          "' cannot be a CSV column name (empty, or holds ',', ';', a line break or edge spaces)"));
    }
    if (!seen.emplace(name, c + 1).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("recording: channel_names[", c, "]: duplicate name '", name, "'"));
    }
    if (recording.columns[c].size() != recording.time_ns.size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "recording: columns[", c, "] ('", name, "') has ", recording.columns[c].size(),
          " values, time_ns has ", recording.time_ns.size()));
    }
  }
  for (size_t i = 1; i < recording.time_ns.size(); ++i) {
    if (recording.time_ns[i] <= recording.time_ns[i - 1]) {
      return absl::InvalidArgumentError(absl::StrCat("recording: time_ns[", i, "] = ",
                                                     recording.time_ns[i], " is not after time_ns[",
                                                     i - 1, "] = ", recording.time_ns[i - 1]));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<Recording> ParseRecordingCsv(std::string_view text, std::string_view source_name) {
  CsvLineReader lines(text);
  std::string_view line;
  int64_t line_number = 0;
  if (!lines.Next(&line, &line_number)) {
    return CsvError(source_name, 1, 1, "empty file: expected a header line");
  }
  const char separator = line.find(';') != std::string_view::npos ? ';' : ',';
  std::vector<std::string_view> fields;
  SplitCsvFields(line, separator, &fields);

  TimeColumn time_kind;
  if (fields[0] == "time_ns") {
    time_kind = TimeColumn::kNs;
  } else if (fields[0] == "time_s") {
    time_kind = TimeColumn::kSeconds;
  } else if (fields[0] == "datetime") {
    time_kind = TimeColumn::kDatetime;
  } else {
    return CsvError(source_name, line_number, 1,
                    absl::StrFormat("first column must be time_ns, time_s or datetime, got '%s'",
                                    fields[0]));
  }
  Recording recording;
  std::map<std::string_view, size_t> seen;
  for (size_t c = 0; c < fields.size(); ++c) {
    if (fields[c].empty()) {
      return CsvError(source_name, line_number, static_cast<int64_t>(c + 1), "empty column name");
    }
    const auto [it, inserted] = seen.emplace(fields[c], c + 1);
    if (!inserted) {
      return CsvError(source_name, line_number, static_cast<int64_t>(c + 1),
                      absl::StrFormat("duplicate column name '%s' (also column %d)", fields[c],
                                      it->second));
    }
    if (c > 0) recording.channel_names.emplace_back(fields[c]);
  }
  const size_t width = fields.size();
  const size_t rows_hint = static_cast<size_t>(std::count(text.begin(), text.end(), '\n'));
  recording.time_ns.reserve(rows_hint);
  recording.columns.assign(width - 1, {});
  for (auto& column : recording.columns) column.reserve(rows_hint);

  int64_t previous_line = 0;
  while (lines.Next(&line, &line_number)) {
    SplitCsvFields(line, separator, &fields);
    if (absl::Status s = CheckCsvFieldCount(source_name, line_number, fields.size(), width); !s.ok()) {
      return s;
    }
    int64_t t = 0;
    if (!ParseTime(time_kind, fields[0], &t)) {
      return CsvError(source_name, line_number, 1,
                      absl::StrFormat("'%s' is not %s", fields[0], TimeFormatName(time_kind)));
    }
    if (!recording.time_ns.empty() && t <= recording.time_ns.back()) {
      return CsvError(source_name, line_number, 1,
                      absl::StrFormat("time '%s' (%d ns) is not after the previous sample's "
                                      "(%d ns, line %d)",
                                      fields[0], t, recording.time_ns.back(), previous_line));
    }
    recording.time_ns.push_back(t);
    previous_line = line_number;
    for (size_t c = 1; c < width; ++c) {
      double value = kNaN;
      if (!fields[c].empty() && !ParseCsvDouble(fields[c], &value)) {
        return CsvError(source_name, line_number, static_cast<int64_t>(c + 1),
                        absl::StrFormat("'%s' is not a number", fields[c]));
      }
      recording.columns[c - 1].push_back(value);
    }
  }
  return recording;
}

absl::StatusOr<Recording> ReadRecordingCsv(const std::string& path) {
  absl::StatusOr<std::string> text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParseRecordingCsv(*text, path);
}

absl::Status WriteRecordingCsv(const Recording& recording, const std::string& path) {
  if (absl::Status valid = ValidateForWriting(recording); !valid.ok()) return valid;
  absl::StatusOr<AtomicTextFile> file = AtomicTextFile::Create(path);
  if (!file.ok()) return file.status();
  std::string buffer = "time_ns";
  for (const std::string& name : recording.channel_names) absl::StrAppend(&buffer, ",", name);
  buffer.push_back('\n');
  constexpr size_t kChunk = 1 << 16;
  for (size_t i = 0; i < recording.time_ns.size(); ++i) {
    AppendCsvInt64(recording.time_ns[i], &buffer);
    for (const std::vector<double>& column : recording.columns) {
      buffer.push_back(',');
      AppendCsvDouble(column[i], &buffer);
    }
    buffer.push_back('\n');
    if (buffer.size() >= kChunk) {
      file->Write(buffer);
      buffer.clear();
    }
  }
  file->Write(buffer);
  return file->Commit();
}

}  // namespace hotfire::formats
