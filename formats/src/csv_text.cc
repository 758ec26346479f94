#include "hotfire/formats/csv_text.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace hotfire::formats {
namespace {

bool IsBlank(char c) { return c == ' ' || c == '\t'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsBlank(s.back())) s.remove_suffix(1);
  return s;
}

}  // namespace

CsvLineReader::CsvLineReader(std::string_view text) : rest_(text) {
  constexpr std::string_view kBom = "\xEF\xBB\xBF";
  if (rest_.substr(0, kBom.size()) == kBom) rest_.remove_prefix(kBom.size());
}

bool CsvLineReader::Next(std::string_view* line, int64_t* line_number) {
  while (!rest_.empty()) {
    const size_t end = rest_.find('\n');
    std::string_view current = rest_.substr(0, end);
    rest_ = end == std::string_view::npos ? std::string_view() : rest_.substr(end + 1);
    const int64_t number = next_line_number_++;
    if (!current.empty() && current.back() == '\r') current.remove_suffix(1);
    if (current.empty()) continue;
    *line = current;
    *line_number = number;
    return true;
  }
  return false;
}

void SplitCsvFields(std::string_view line, char separator, std::vector<std::string_view>* fields) {
  fields->clear();
  while (true) {
    const size_t end = line.find(separator);
    fields->push_back(Trim(line.substr(0, end)));
    if (end == std::string_view::npos) return;
    line.remove_prefix(end + 1);
  }
}

absl::Status CsvError(std::string_view source, int64_t line, int64_t column, std::string_view what) {
  return absl::InvalidArgumentError(absl::StrFormat("%s:%d:%d: %s", source, line, column, what));
}

absl::Status CheckCsvHeader(std::string_view source, int64_t line_number,
                            const std::vector<std::string_view>& fields,
                            std::span<const std::string_view> expected) {
  std::string wanted;
  for (const std::string_view name : expected) {
    if (!wanted.empty()) wanted.push_back(',');
    wanted.append(name);
  }
  for (size_t c = 0; c < expected.size(); ++c) {
    if (c >= fields.size()) {
      return CsvError(source, line_number, static_cast<int64_t>(c + 1),
                      absl::StrCat("header ends early, expected '", wanted, "'"));
    }
    if (fields[c] != expected[c]) {
      return CsvError(source, line_number, static_cast<int64_t>(c + 1),
                      absl::StrFormat("expected column '%s', got '%s' (the header is '%s')",
                                      expected[c], fields[c], wanted));
    }
  }
  if (fields.size() > expected.size()) {
    return CsvError(source, line_number, static_cast<int64_t>(expected.size() + 1),
                    absl::StrFormat("unexpected column '%s' (the header is '%s')",
                                    fields[expected.size()], wanted));
  }
  return absl::OkStatus();
}

bool ParseCsvDouble(std::string_view cell, double* value) {
  if (cell.empty()) return false;
  const char* const end = cell.data() + cell.size();
  const auto [ptr, ec] = std::from_chars(cell.data(), end, *value);
  // A value out of double's range is not silently turned into 0 or inf.
  return ec == std::errc() && ptr == end;
}

bool ParseCsvInt64(std::string_view cell, int64_t* value) {
  if (cell.empty()) return false;
  const char* const end = cell.data() + cell.size();
  const auto [ptr, ec] = std::from_chars(cell.data(), end, *value);
  return ec == std::errc() && ptr == end;
}

absl::Status CheckCsvFieldCount(std::string_view source, int64_t line, size_t got, size_t expected) {
  if (got == expected) return absl::OkStatus();
  return CsvError(source, line, static_cast<int64_t>(std::min(got, expected) + 1),
                  absl::StrCat("expected ", expected, " fields as in the header, got ", got));
}

absl::Status ParseCsvInterval(std::string_view start_cell, std::string_view end_cell, std::string_view source,
                              int64_t line, int64_t column, int64_t* start_ns, int64_t* end_ns) {
  if (!ParseCsvInt64(start_cell, start_ns)) {
    return CsvError(source, line, column,
                    absl::StrFormat("start_ns '%s' is not an integer number of nanoseconds", start_cell));
  }
  if (!ParseCsvInt64(end_cell, end_ns)) {
    return CsvError(source, line, column + 1,
                    absl::StrFormat("end_ns '%s' is not an integer number of nanoseconds", end_cell));
  }
  if (*end_ns < *start_ns) {
    return CsvError(source, line, column + 1, absl::StrCat("end_ns ", *end_ns, " is before start_ns ", *start_ns));
  }
  return absl::OkStatus();
}

void AppendCsvDouble(double value, std::string* out) {
  if (std::isnan(value)) {  // to_chars would write "-nan" for a negative NaN
    out->append("nan");
    return;
  }
  char buffer[32];  // the longest shortest form, "-2.2250738585072014e-308", is 24 characters
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->append(buffer, result.ptr);
}

void AppendCsvInt64(int64_t value, std::string* out) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->append(buffer, result.ptr);
}

std::string FormatCsvDouble(double value) {
  std::string out;
  AppendCsvDouble(value, &out);
  return out;
}

bool IsWritableCsvCell(std::string_view text) {
  if (text.find_first_of(",;\r\n") != std::string_view::npos) return false;
  return Trim(text).size() == text.size();
}

}  // namespace hotfire::formats
