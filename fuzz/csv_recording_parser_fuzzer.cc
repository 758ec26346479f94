// CsvRecordingParser on arbitrary bytes: no crash, no sanitizer report, and the property the
// parser promises: the input split in two anywhere (the first byte picks where) gives the same
// rows, channels and error as the input fed whole. Seeds in corpus/csv_recording.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "hotfire/formats/csv_recording_parser.h"

namespace {

struct Outcome {
  std::vector<std::string> channels;
  std::vector<int64_t> time_ns;
  std::vector<std::vector<double>> columns;
  std::string error;
};

bool SameBits(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!(a[i] == b[i] || (a[i] != a[i] && b[i] != b[i]))) return false;
  }
  return true;
}

Outcome Parse(std::string_view first, std::string_view second) {
  hotfire::formats::RecordingOptions options;
  options.max_line_bytes = 4096;  // small, so the limit is reached too
  absl::StatusOr<hotfire::formats::CsvRecordingParser> parser =
      hotfire::formats::CsvRecordingParser::Create("fuzz.csv", options);
  if (!parser.ok()) std::abort();
  Outcome out;
  absl::Status status = parser->Feed(first);
  if (status.ok()) status = parser->Feed(second);
  if (status.ok()) status = parser->Finish();
  hotfire::formats::SampleBlock block;
  parser->TakeRows(&block);
  out.channels = parser->channel_names();
  out.time_ns = block.time_ns;
  out.columns = block.columns;
  out.error = std::string(status.message());
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string_view input(reinterpret_cast<const char*>(data) + 1, size - 1);
  const size_t at = input.empty() ? 0 : data[0] % (input.size() + 1);
  const Outcome whole = Parse(input, "");
  const Outcome split = Parse(input.substr(0, at), input.substr(at));
  if (whole.channels != split.channels || whole.time_ns != split.time_ns || whole.error != split.error ||
      whole.columns.size() != split.columns.size()) {
    std::abort();
  }
  for (size_t c = 0; c < whole.columns.size(); ++c) {
    if (!SameBits(whole.columns[c], split.columns[c])) std::abort();
  }
  return 0;
}
