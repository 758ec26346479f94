// The pieces of CSV text every file format here shares: lines with their numbers, fields split on
// one separator character, numbers in shortest round-trip form, and error messages of the form
// "<file>:<line>:<column>: <what>" (1-based line; column = 1-based FIELD number, not a character
// offset, since that is what a person finds in a spreadsheet).
//
// Dialect: no quoting (names and cells never contain the separator), CRLF and LF both end a line,
// a UTF-8 byte-order mark before the header is skipped, lines that are empty are skipped, spaces
// and tabs around a cell are ignored. Numbers are parsed and printed with std::from_chars /
// std::to_chars (locale-independent); every NaN prints as "nan", and "nan", "inf", "-inf" parse.
//
// Plain functions and a cursor over caller-owned text: thread-compatible.
#ifndef HOTFIRE_FORMATS_CSV_TEXT_H_
#define HOTFIRE_FORMATS_CSV_TEXT_H_

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"

namespace hotfire::formats {

// Iterates over the non-empty lines of `text` (which must outlive it), without their line ending.
class CsvLineReader {
 public:
  explicit CsvLineReader(std::string_view text);
  // The next non-empty line and its 1-based number; false at the end of the text.
  bool Next(std::string_view* line, int64_t* line_number);

 private:
  std::string_view rest_;
  int64_t next_line_number_ = 1;
};

// Splits `line` on `separator` into `fields` (cleared first), trimming spaces and tabs.
void SplitCsvFields(std::string_view line, char separator, std::vector<std::string_view>* fields);

// The header line of a fixed-column format: `fields` must be exactly `expected`, in order.
// Returns the first difference as a CsvError.
absl::Status CheckCsvHeader(std::string_view source, int64_t line_number,
                            const std::vector<std::string_view>& fields,
                            std::span<const std::string_view> expected);

// InvalidArgumentError("<source>:<line>:<column>: <what>").
absl::Status CsvError(std::string_view source, int64_t line, int64_t column, std::string_view what);

// Strict parses of a whole cell: no leading '+', no trailing characters.
bool ParseCsvDouble(std::string_view cell, double* value);  // "" -> false; "nan", "inf" accepted
bool ParseCsvInt64(std::string_view cell, int64_t* value);

// A data line must have as many fields as the header: "expected N fields as in the header, got M",
// at the first missing or extra field.
absl::Status CheckCsvFieldCount(std::string_view source, int64_t line, size_t got, size_t expected);

// The `start_ns,end_ns` pair of an interval (labels, episodes) in fields `column` and
// `column + 1` (1-based): both integers, end not before start; errors name the cell.
absl::Status ParseCsvInterval(std::string_view start_cell, std::string_view end_cell, std::string_view source,
                              int64_t line, int64_t column, int64_t* start_ns, int64_t* end_ns);

// Appends `value` in shortest round-trip form ("0.1", "1e-300", "-0", "nan", "inf").
void AppendCsvDouble(double value, std::string* out);
void AppendCsvInt64(int64_t value, std::string* out);
std::string FormatCsvDouble(double value);

// True when `text` reads back unchanged as one cell: free of the separators ',' and ';', of line
// breaks, and of leading or trailing spaces and tabs. The empty string is writable.
bool IsWritableCsvCell(std::string_view text);

}  // namespace hotfire::formats

#endif  // HOTFIRE_FORMATS_CSV_TEXT_H_
