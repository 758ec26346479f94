// Reading a whole recording for the commands that need all of it at once (replay, tune,
// evaluate): through OpenRecording (CSV, or HDF5 where built in) with the time zone of their
// --timezone flag, the reader's warnings printed on stderr ("warning: ..."), and a bound on its
// samples so that one file cannot take the machine's memory. `hotfire detect` streams instead.
//
// Thread-compatible.
#ifndef HOTFIRE_CLIENTS_CLI_RECORDING_INPUT_H_
#define HOTFIRE_CLIENTS_CLI_RECORDING_INPUT_H_

#include <cstdint>
#include <string>

#include <CLI/CLI.hpp>

#include "absl/status/statusor.h"
#include "hotfire/recording.h"

namespace hotfire::cli {

// 20 million samples: 5.5 h at 1 kHz, about 1 GB with 5 channels; and at most 200 million values
// (1.6 GB) however many channels the file has.
inline constexpr int64_t kMaxWholeRecordingSamples = 20'000'000;
inline constexpr int64_t kMaxWholeRecordingValues = 200'000'000;

// Adds --timezone (the IANA zone of datetimes without a UTC offset) to `app`.
void AddTimezoneFlag(CLI::App& app, std::string* timezone);

// The whole recording at `path`, of at most `max_samples` samples and kMaxWholeRecordingValues
// values; errors name the file (and line), as the readers' do.
absl::StatusOr<Recording> ReadWholeRecordingFile(const std::string& path, const std::string& timezone,
                                                 int64_t max_samples = kMaxWholeRecordingSamples);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_RECORDING_INPUT_H_
