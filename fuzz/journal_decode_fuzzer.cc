// libFuzzer target for hotfire::journal::DecodeLog: arbitrary bytes as a session-log file.
//
// Besides what the sanitizers catch (reads out of bounds, overflow, leaks), it checks the
// decoder's contract on every input:
//   - an error only for a non-empty input whose first bytes are neither kFileHeader nor a
//     prefix of it;
//   - file_bytes is the input's size, 0 <= good_bytes <= file_bytes;
//   - kFileHeader + the re-encoded records is exactly the first good_bytes bytes (so nothing
//     was invented, skipped or changed), and the payloads together fit in the input;
//   - tail_problem is empty exactly when the good records reach the end of the input;
//   - decoding just the good prefix again gives the same records and a clean tail.
// A broken invariant prints which one and aborts, which libFuzzer reports as a crash.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "hotfire/journal/record_codec.h"

namespace {

using hotfire::journal::DecodedLog;
using hotfire::journal::DecodeLog;
using hotfire::journal::kFileHeader;

void Require(bool condition, const char* what) {
  if (condition) return;
  std::fprintf(stderr, "journal_decode_fuzzer: invariant broken: %s\n", what);
  std::abort();
}

bool IsHeaderPrefix(std::string_view in) {
  return in.size() < kFileHeader.size() && kFileHeader.substr(0, in.size()) == in;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const absl::StatusOr<DecodedLog> log = DecodeLog(in);
  const bool header_ok = in.substr(0, kFileHeader.size()) == kFileHeader;
  if (!log.ok()) {
    Require(!in.empty() && !header_ok && !IsHeaderPrefix(in), "an error for an input with a good or torn header");
    return 0;
  }
  Require(in.empty() || header_ok || IsHeaderPrefix(in), "a wrong header decoded without an error");
  Require(log->file_bytes == static_cast<int64_t>(size), "file_bytes is not the input's size");
  Require(log->good_bytes >= 0 && log->good_bytes <= log->file_bytes, "good_bytes outside [0, file_bytes]");

  if (!header_ok) {  // empty, or a torn header
    Require(log->records.empty() && log->good_bytes == 0, "records without a whole header");
    Require(log->tail_problem.empty() == in.empty(), "tail_problem and a torn header disagree");
    return 0;
  }

  std::string reencoded(kFileHeader);
  size_t payload_bytes = 0;
  for (const std::string& record : log->records) {
    hotfire::journal::AppendRecord(record, &reencoded);
    payload_bytes += record.size();
  }
  Require(payload_bytes <= size, "payloads larger than the input");
  Require(reencoded == in.substr(0, static_cast<size_t>(log->good_bytes)),
          "header + re-encoded records differ from the first good_bytes bytes");
  Require(log->tail_problem.empty() == (log->good_bytes == log->file_bytes),
          "tail_problem set with nothing bad, or empty with a bad tail");

  const absl::StatusOr<DecodedLog> again = DecodeLog(in.substr(0, static_cast<size_t>(log->good_bytes)));
  Require(again.ok() && again->records == log->records && again->good_bytes == log->good_bytes &&
              again->tail_problem.empty(),
          "the good prefix does not decode to the same records, cleanly");
  return 0;
}
