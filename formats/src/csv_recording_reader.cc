// The CSV RecordingReader: a file read in 64 KiB chunks into a CsvRecordingParser, so memory is
// one chunk, one partial line and the rows asked for, whatever the file's size.
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <memory>
#include <utility>

#include "absl/strings/str_cat.h"
#include "hotfire/formats/csv_recording_parser.h"
#include "hotfire/formats/recording_csv.h"

namespace hotfire::formats {
namespace {

constexpr size_t kChunkBytes = 1 << 16;

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

class CsvRecordingReader final : public RecordingReader {
 public:
  CsvRecordingReader(File file, CsvRecordingParser parser) : file_(std::move(file)), parser_(std::move(parser)) {}

  // Reads until the header is parsed (or the file ends). An error in a data line of the same
  // chunk waits for the Read that reaches it, after the rows before it.
  absl::Status ReadHeader() {
    while (!parser_.header_read() && !at_end_ && error_.ok()) FeedChunk();
    return parser_.header_read() ? absl::OkStatus() : error_;
  }

  const std::vector<std::string>& channel_names() const override { return parser_.channel_names(); }
  const std::string& source_name() const override { return parser_.source_name(); }
  std::vector<std::string> TakeWarnings() override { return parser_.TakeWarnings(); }

  // The rows parsed before an error come first; then every Read returns the error.
  absl::StatusOr<int64_t> Read(int64_t max_rows, SampleBlock* block) override {
    max_rows = std::max<int64_t>(max_rows, 1);
    while (parser_.pending_rows() < max_rows && !at_end_ && error_.ok()) FeedChunk();
    if (parser_.pending_rows() == 0 && !error_.ok()) return error_;
    return parser_.TakeRows(block, max_rows);
  }

 private:
  void Fail(absl::Status status) { error_ = std::move(status); }

  // One chunk into the parser; at the end of the file, Finish. Errors land in error_.
  void FeedChunk() {
    chunk_.resize(kChunkBytes);
    const size_t n = std::fread(chunk_.data(), 1, chunk_.size(), file_.get());
    if (n < chunk_.size() && std::ferror(file_.get()) != 0) {
      return Fail(absl::ErrnoToStatus(errno, absl::StrCat("cannot read '", parser_.source_name(), "'")));
    }
    if (absl::Status s = parser_.Feed(std::string_view(chunk_.data(), n)); !s.ok()) return Fail(s);
    if (n == 0) {
      at_end_ = true;
      if (absl::Status s = parser_.Finish(); !s.ok()) return Fail(s);
    }
  }

  File file_;
  CsvRecordingParser parser_;
  std::string chunk_;
  bool at_end_ = false;
  absl::Status error_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<RecordingReader>> OpenCsvRecording(const std::string& path,
                                                                  const RecordingOptions& options) {
  absl::StatusOr<CsvRecordingParser> parser = CsvRecordingParser::Create(path, options);
  if (!parser.ok()) return parser.status();
  File file(std::fopen(path.c_str(), "rb"));
  if (file == nullptr) return absl::ErrnoToStatus(errno, absl::StrCat("cannot open '", path, "'"));
  auto reader = std::make_unique<CsvRecordingReader>(std::move(file), *std::move(parser));
  if (absl::Status s = reader->ReadHeader(); !s.ok()) return s;
  return reader;
}

}  // namespace hotfire::formats
