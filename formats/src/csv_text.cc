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

void CsvRecordScanner::set_separators(std::string_view separators) {
  separator_a_ = separators.empty() ? '\0' : separators.front();
  separator_b_ = separators.size() < 2 ? separator_a_ : separators[1];
}

void CsvRecordScanner::SkipPlain(std::string_view plain) {
  for (size_t i = plain.size(); i > 0; --i) {
    if (IsBlank(plain[i - 1])) continue;
    state_ = IsSeparator(plain[i - 1]) ? State::kCellStart : State::kUnquoted;
    return;
  }
}

size_t CsvRecordScanner::FindEnd(std::string_view data) {
  size_t pos = 0;
  while (pos < data.size()) {
    switch (state_) {
      case State::kCellStart:
      case State::kUnquoted: {
        // The common case, a line without quotes, is two memchr.
        const size_t newline = data.find('\n', pos);
        const size_t stop = newline == std::string_view::npos ? data.size() : newline;
        const size_t quote = data.substr(0, stop).find('"', pos);
        if (quote == std::string_view::npos) {
          if (newline != std::string_view::npos) {
            Reset();
            return newline;
          }
          SkipPlain(data.substr(pos));
          return std::string_view::npos;
        }
        SkipPlain(data.substr(pos, quote - pos));
        state_ = state_ == State::kCellStart ? State::kQuoted : State::kUnquoted;
        pos = quote + 1;
        break;
      }
      case State::kQuoted: {
        const size_t quote = data.find('"', pos);
        if (quote == std::string_view::npos) return std::string_view::npos;
        state_ = State::kQuoteInQuoted;
        pos = quote + 1;
        break;
      }
      case State::kQuoteInQuoted: {
        const char c = data[pos];
        if (c == '\n') {
          Reset();
          return pos;
        }
        state_ = c == '"' ? State::kQuoted : IsSeparator(c) ? State::kCellStart : State::kUnquoted;
        ++pos;
        break;
      }
    }
  }
  return std::string_view::npos;
}

bool SplitQuotedCsvFields(std::string_view record, char separator, std::vector<std::string_view>* fields,
                          std::string* scratch, CsvSplitError* error) {
  fields->clear();
  scratch->clear();
  scratch->reserve(record.size());  // unescaping only shortens: the views below stay valid
  const size_t n = record.size();
  size_t pos = 0;
  while (true) {
    while (pos < n && IsBlank(record[pos])) ++pos;
    if (pos < n && record[pos] == '"') {
      const size_t start = scratch->size();
      bool closed = false;
      ++pos;
      while (pos < n) {
        const size_t quote = record.find('"', pos);
        if (quote == std::string_view::npos) break;
        scratch->append(record.substr(pos, quote - pos));
        if (quote + 1 < n && record[quote + 1] == '"') {
          scratch->push_back('"');
          pos = quote + 2;
          continue;
        }
        pos = quote + 1;
        closed = true;
        break;
      }
      if (!closed) {
        *error = {fields->size(), "a quoted cell is not closed (a '\"' is missing)"};
        return false;
      }
      fields->emplace_back(scratch->data() + start, scratch->size() - start);
      while (pos < n && IsBlank(record[pos])) ++pos;
      if (pos == n) return true;
      if (record[pos] != separator) {
        *error = {fields->size() - 1, "text after the closing quote of a quoted cell"};
        return false;
      }
      ++pos;
      continue;
    }
    const size_t end = record.find(separator, pos);
    const std::string_view cell = Trim(record.substr(pos, end == std::string_view::npos ? n - pos : end - pos));
    if (cell.find('"') != std::string_view::npos) {
      *error = {fields->size(),
                "a '\"' inside an unquoted cell (quote the whole cell and double the quotes in it: \"a\"\"b\")"};
      return false;
    }
    fields->push_back(cell);
    if (end == std::string_view::npos) return true;
    pos = end + 1;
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

bool ParseCsvDecimal(std::string_view cell, char separator, double* value) {
  const size_t comma = cell.find(',');
  if (separator != ';' || comma == std::string_view::npos) return ParseCsvDouble(cell, value);
  if (cell.find(',', comma + 1) != std::string_view::npos || cell.find('.') != std::string_view::npos) return false;
  char buffer[64];  // longer than any number a person writes with a decimal comma
  if (cell.size() > sizeof(buffer)) return false;
  std::copy(cell.begin(), cell.end(), buffer);
  buffer[comma] = '.';
  return ParseCsvDouble(std::string_view(buffer, cell.size()), value);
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
