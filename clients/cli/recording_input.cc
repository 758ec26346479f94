#include "recording_input.h"

#include <algorithm>
#include <cstdio>
#include <memory>

#include "hotfire/formats/recording_reader.h"

namespace hotfire::cli {

void AddTimezoneFlag(CLI::App& app, std::string* timezone) {
  app.add_option("--timezone", *timezone,
                 "IANA time zone (e.g. Europe/Paris) of a recording's datetime values without a UTC offset; default: "
                 "read them as UTC, with a warning");
}

absl::StatusOr<Recording> ReadWholeRecordingFile(const std::string& path, const std::string& timezone,
                                                 int64_t max_samples) {
  formats::RecordingOptions options;
  options.timezone = timezone;
  absl::StatusOr<std::unique_ptr<formats::RecordingReader>> reader = formats::OpenRecording(path, options);
  if (!reader.ok()) return reader.status();
  const auto channels = static_cast<int64_t>(std::max<size_t>((*reader)->channel_names().size(), 1));
  absl::StatusOr<Recording> recording =
      formats::ReadWholeRecording(**reader, std::min(max_samples, kMaxWholeRecordingValues / channels));
  for (const std::string& line : (*reader)->TakeWarnings()) std::fprintf(stderr, "warning: %s\n", line.c_str());
  return recording;
}

}  // namespace hotfire::cli
