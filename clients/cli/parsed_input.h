// ParsedInput: `hotfire stream`'s side of stdin. Bytes go into the CSV push parser
// (formats::CsvRecordingParser); the rows it parses come out as the run configuration's
// SampleBatches (client::RecordingBatcher: one column per configured channel, by name). It also
// knows how long its oldest unsent row has waited, so the caller sends once `batch_samples`
// rows are ready or that row has waited `max_delay`, whichever comes first: at 1 kHz batches fill
// as usual, at 10 Hz every sample still reaches the server within max_delay of its line.
//
// Not thread-safe (the input loop's).
#ifndef HOTFIRE_CLIENTS_CLI_PARSED_INPUT_H_
#define HOTFIRE_CLIENTS_CLI_PARSED_INPUT_H_

#include <cstdint>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "hotfire/formats/csv_recording_parser.h"
#include "hotfire/recording.h"
#include "hotfire/run_config.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::cli {

class ParsedInput {
 public:
  // `config` must outlive this.
  ParsedInput(formats::CsvRecordingParser parser, const RunConfig* config, int64_t batch_samples,
              absl::Duration max_delay)
      : parser_(std::move(parser)), config_(config), batch_samples_(batch_samples), max_delay_(max_delay) {}

  // The parser's error (naming the source, line and column) as it is; the rows before it stay
  // pending. `now` starts the oldest row's clock when rows appear.
  absl::Status Feed(std::string_view bytes, absl::Time now);
  absl::Status Finish(absl::Time now);

  // Rows are ready to send: a full batch, or the oldest has waited max_delay.
  bool Due(absl::Time now) const;
  // How long the caller may wait for more input before Due (InfiniteDuration with no row held).
  absl::Duration WaitAllowed(absl::Time now) const;
  int64_t pending() const { return parser_.pending_rows(); }

  // Every row parsed so far as batches of at most batch_samples, in order. INVALID_ARGUMENT
  // naming the channel when a configured channel has no column in the header. `rows`, if not
  // null, receives the rows as a Recording too (e.g. for a plausibility check of the first ones).
  absl::StatusOr<std::vector<v1::SampleBatch>> TakeBatches(Recording* rows = nullptr);

  const formats::CsvRecordingParser& parser() const { return parser_; }
  std::vector<std::string> TakeWarnings() { return parser_.TakeWarnings(); }

 private:
  void StartClock(absl::Time now);

  formats::CsvRecordingParser parser_;
  const RunConfig* const config_;
  const int64_t batch_samples_;
  const absl::Duration max_delay_;
  absl::Time oldest_since_ = absl::InfiniteFuture();  // when the oldest pending row was parsed
};

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_PARSED_INPUT_H_
