// The pieces of CSV text every file format here shares: lines with their numbers, fields split on
// one separator character, numbers in shortest round-trip form, and error messages of the form
// "<file>:<line>:<column>: <what>" (1-based line; column = 1-based FIELD number, not a character
// offset, since that is what a person finds in a spreadsheet).
//
// Dialect: CRLF and LF both end a line, a UTF-8 byte-order mark before the header is skipped,
// lines that are empty are skipped, spaces and tabs around a cell are ignored. Numbers are parsed
// and printed with std::from_chars / std::to_chars (locale-independent); every NaN prints as
// "nan", and "nan", "inf", "-inf" parse. The fixed-column formats Hotfire writes (labels,
// outputs, episodes) have no quoting: their names and cells never contain the separator
// (SplitCsvFields). Recordings, which come from acquisition systems, are read with RFC 4180
// quoting (CsvRecordScanner, SplitQuotedCsvFields): a cell that starts with '"' (after blanks)
// is quoted, may hold the separator and line breaks, and writes a '"' as '""'; a '"' anywhere
// else in a cell is an error. In a ';'-separated recording a number may use a decimal comma
// ("1,5" is 1.5) or a decimal point ("1.5"), cell by cell: with ';' as the separator a ',' cannot
// be anything else, so both read unambiguously; a number holding both (a thousands separator,
// "1.234,5") is refused (ParseCsvDecimal).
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

// Splits `line` on `separator` into `fields` (cleared first), trimming spaces and tabs. No quoting.
void SplitCsvFields(std::string_view line, char separator, std::vector<std::string_view>* fields);

// Finds where the records of RFC 4180 text end, in text that may arrive in pieces split
// anywhere: a record ends at a '\n' outside a quoted cell. A '"' opens a quoted cell only at
// the start of a cell (after blanks); inside one, '""' is a quote and a lone '"' closes it. A
// stray '"' inside an unquoted cell does not open anything, so one bad cell cannot swallow the
// lines after it (SplitQuotedCsvFields then names it). Keeps its state between calls.
class CsvRecordScanner {
 public:
  // The characters that separate cells: ",;" until a header has said which, then that one.
  void set_separators(std::string_view separators);
  // Scans `data`, the continuation of the current record. Returns the index of the '\n' that ends
  // the record (the scanner is then ready for the next record), or npos when the record goes on
  // past `data`.
  size_t FindEnd(std::string_view data);
  // True when the text so far ends inside a quoted cell (an unclosed quote at the end of input).
  bool in_quotes() const { return state_ == State::kQuoted; }
  void Reset() { state_ = State::kCellStart; }

 private:
  enum class State { kCellStart, kUnquoted, kQuoted, kQuoteInQuoted };
  bool IsSeparator(char c) const { return c == separator_a_ || c == separator_b_; }
  void SkipPlain(std::string_view plain);  // the state after text with no '"' and no '\n'

  State state_ = State::kCellStart;
  char separator_a_ = ',';
  char separator_b_ = ';';
};

// Where and why a record did not split.
struct CsvSplitError {
  size_t field = 0;    // 0-based
  std::string reason;  // "a quoted cell is not closed", ...
};

// Splits one record (without its line ending) on `separator` into `fields` (cleared first) with
// RFC 4180 quoting: blanks around a cell are trimmed, a quoted cell's content is kept as it is
// (blanks, separators, line breaks) with '""' read as '"'. Unquoted cells are views of `record`;
// quoted ones views of `*scratch` (cleared and reserved to record.size() first, so the views stay
// valid until the next call). False, with *error set, for a '"' inside an unquoted cell, text
// after a closing quote, or a quoted cell that is not closed.
bool SplitQuotedCsvFields(std::string_view record, char separator, std::vector<std::string_view>* fields,
                          std::string* scratch, CsvSplitError* error);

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
// A recording's number: ParseCsvDouble, and with `separator` ';' also a decimal comma ("1,5" is
// 1.5). A cell with both ',' and '.', or two ',', is refused (a thousands separator is not read).
bool ParseCsvDecimal(std::string_view cell, char separator, double* value);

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
