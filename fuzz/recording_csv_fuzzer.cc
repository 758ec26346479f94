// libFuzzer target for formats::CsvRecordingParser (csv_recording_parser.h), the push parser
// every CSV recording is read through (files in 64 KiB chunks, `hotfire stream`'s stdin as it
// arrives).
//
// Input layout (make_corpus.py writes seeds in it):
//   byte 0      options: bits 0-1 max_line_bytes (1 MiB, 16, 64, 200), bit 2 timezone
//               "Europe/Paris" (else none: UTC with a warning), bit 3 take the rows between
//               pieces in blocks of at most 1-3 rows (else only at the end)
//   byte 1      k = byte % 9 split points
//   next 2k     the split points, little-endian uint16, each modulo (text size + 1)
//   the rest    the CSV text
//
// The oracle, besides what the sanitizers catch: the text fed whole (one Feed, Finish) and fed in
// the pieces the split points cut (some empty, mid-line, mid-quote, mid-BOM) give the same rows
// (times and values bit for bit, NaN included), header, warnings, line numbers and the same final
// status (code and message). Also: an error is sticky (every later Feed returns it), is
// INVALID_ARGUMENT and starts with the source name; a good parse's times increase strictly and
// every column has one value per time.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "fuzz_require.h"
#include "hotfire/formats/csv_recording_parser.h"
#include "hotfire/formats/recording_reader.h"

namespace {

using hotfire::formats::CsvRecordingParser;
using hotfire::formats::RecordingOptions;
using hotfire::formats::SampleBlock;

constexpr char kTarget[] = "recording_csv_fuzzer";
constexpr std::string_view kSource = "run.csv";

void Require(bool condition, const char* what, std::string_view detail = {}) {
  hotfire::fuzz::Require(condition, kTarget, what, detail);
}

// Everything a caller can observe of one parse.
struct Outcome {
  absl::Status status;
  bool header_read = false;
  std::string time_column;
  std::vector<std::string> channels;
  char separator = ',';
  std::vector<int64_t> time_ns;
  std::vector<std::vector<uint64_t>> columns;  // the doubles' bits, so NaN == NaN
  std::vector<std::string> warnings;
  int64_t rows_parsed = 0;
  int64_t last_row_line = 0;
};

void Append(const SampleBlock& block, Outcome* out) {
  Require(block.columns.size() == out->columns.size(), "a block's column count is not the channel count");
  for (const std::vector<double>& column : block.columns) {
    Require(column.size() == block.time_ns.size(), "a block's column is not as long as its times");
  }
  out->time_ns.insert(out->time_ns.end(), block.time_ns.begin(), block.time_ns.end());
  for (size_t c = 0; c < block.columns.size(); ++c) {
    for (const double value : block.columns[c]) {
      uint64_t bits = 0;
      std::memcpy(&bits, &value, sizeof bits);
      out->columns[c].push_back(bits);
    }
  }
}

// Feeds `pieces` in order, taking rows between them in blocks of at most `take_max` rows when
// `take_max` > 0, then finishes and takes the rest.
Outcome Parse(const std::vector<std::string_view>& pieces, const RecordingOptions& options, int64_t take_max) {
  absl::StatusOr<CsvRecordingParser> created = CsvRecordingParser::Create(std::string(kSource), options);
  Require(created.ok(), "Create refused good options", created.status().ToString());
  CsvRecordingParser& parser = *created;
  Outcome out;
  SampleBlock block;
  absl::Status first_error;
  for (const std::string_view piece : pieces) {
    const absl::Status fed = parser.Feed(piece);
    if (!first_error.ok()) Require(fed == first_error, "Feed after an error returned another status");
    if (first_error.ok() && !fed.ok()) first_error = fed;
    if (take_max > 0 && parser.header_read()) {
      out.columns.resize(parser.channel_names().size());
      while (parser.pending_rows() > 0) {
        const int64_t before = parser.pending_rows();
        const int64_t taken = parser.TakeRows(&block, take_max);
        Require(taken == block.size() && taken >= 1 && taken <= take_max, "TakeRows(max) took a wrong count");
        Require(parser.pending_rows() == before - taken, "TakeRows(max) left a wrong count pending");
        Append(block, &out);
      }
    }
  }
  out.status = parser.Finish();
  if (!first_error.ok()) Require(out.status == first_error, "Finish after an error returned another status");
  Require(parser.Finish() == out.status, "a second Finish returned another status");
  out.header_read = parser.header_read();
  out.time_column = parser.time_column();
  out.channels = parser.channel_names();
  out.separator = parser.separator();
  out.columns.resize(out.channels.size());
  if (parser.header_read()) {
    parser.TakeRows(&block);
    Append(block, &out);
  }
  Require(parser.pending_rows() == 0, "rows pending after TakeRows");
  out.warnings = parser.TakeWarnings();
  out.rows_parsed = parser.rows_parsed();
  out.last_row_line = parser.last_row_line();
  return out;
}

void CheckAlone(const Outcome& out) {
  Require(out.rows_parsed == static_cast<int64_t>(out.time_ns.size()), "rows_parsed is not the rows taken");
  for (size_t i = 1; i < out.time_ns.size(); ++i) {
    Require(out.time_ns[i] > out.time_ns[i - 1], "times do not increase strictly");
  }
  if (!out.status.ok()) {
    Require(out.status.code() == absl::StatusCode::kInvalidArgument, "an error that is not INVALID_ARGUMENT",
            out.status.ToString());
    Require(std::string(out.status.message()).starts_with(kSource), "an error without the source name",
            out.status.ToString());
  } else {
    Require(out.header_read && !out.time_ns.empty(), "a good parse without a header or a sample");
  }
}

std::string Describe(const Outcome& out) {
  return absl::StrCat(out.status.ToString(), "; rows ", out.time_ns.size(), ", channels ", out.channels.size(),
                      ", last line ", out.last_row_line);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  const uint8_t flags = data[0];
  const size_t cuts = data[1] % 9;
  if (size < 2 + 2 * cuts) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 2 + 2 * cuts, size - 2 - 2 * cuts);

  constexpr int64_t kMaxLineBytes[] = {1 << 20, 16, 64, 200};
  RecordingOptions options;
  options.max_line_bytes = kMaxLineBytes[flags & 3];
  if (flags & 4) options.timezone = "Europe/Paris";
  std::vector<size_t> points;
  for (size_t i = 0; i < cuts; ++i) {
    const size_t raw = data[2 + 2 * i] | (static_cast<size_t>(data[3 + 2 * i]) << 8);
    points.push_back(raw % (text.size() + 1));
  }
  std::sort(points.begin(), points.end());
  std::vector<std::string_view> pieces;
  size_t from = 0;
  for (const size_t point : points) {
    pieces.push_back(text.substr(from, point - from));
    from = point;
  }
  pieces.push_back(text.substr(from));
  const int64_t take_max = (flags & 8) ? 1 + (flags >> 4) % 3 : 0;

  const Outcome whole = Parse({text}, options, 0);
  CheckAlone(whole);
  const Outcome split = Parse(pieces, options, take_max);
  CheckAlone(split);
  const std::string detail = absl::StrCat("whole: ", Describe(whole), "\nsplit: ", Describe(split));
  Require(split.status == whole.status, "split feeding ended with another status than whole feeding", detail);
  Require(split.header_read == whole.header_read && split.time_column == whole.time_column &&
              split.channels == whole.channels && (!whole.header_read || split.separator == whole.separator),
          "split feeding read another header", detail);
  Require(split.time_ns == whole.time_ns, "split feeding gave other times", detail);
  Require(split.columns == whole.columns, "split feeding gave other values", detail);
  Require(split.warnings == whole.warnings, "split feeding gave other warnings", detail);
  Require(split.rows_parsed == whole.rows_parsed && split.last_row_line == whole.last_row_line,
          "split feeding counted other rows or lines", detail);
  return 0;
}
