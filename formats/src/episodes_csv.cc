#include "hotfire/formats/episodes_csv.h"

#include <algorithm>
#include <array>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "hotfire/formats/csv_text.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::formats {
namespace {

constexpr std::array<std::string_view, 5> kHeader = {"detector", "direction", "flag", "start_ns",
                                                     "end_ns"};

std::string_view DirectionName(FlagDirection direction) {
  switch (direction) {
    case FlagDirection::kS1: return "s1";
    case FlagDirection::kS2: return "s2";
  }
  return "";
}

}  // namespace

absl::StatusOr<std::vector<AlarmEpisode>> ParseEpisodesCsv(std::string_view text,
                                                           std::string_view source_name) {
  CsvLineReader lines(text);
  std::string_view line;
  int64_t line_number = 0;
  if (!lines.Next(&line, &line_number)) {
    return CsvError(source_name, 1, 1,
                    "empty file: expected the header 'detector,direction,flag,start_ns,end_ns'");
  }
  std::vector<std::string_view> fields;
  SplitCsvFields(line, ',', &fields);
  if (absl::Status header = CheckCsvHeader(source_name, line_number, fields, kHeader); !header.ok()) {
    return header;
  }
  std::vector<AlarmEpisode> episodes;
  while (lines.Next(&line, &line_number)) {
    SplitCsvFields(line, ',', &fields);
    if (absl::Status s = CheckCsvFieldCount(source_name, line_number, fields.size(), kHeader.size()); !s.ok()) {
      return s;
    }
    AlarmEpisode episode;
    if (fields[0].empty()) return CsvError(source_name, line_number, 1, "empty detector name");
    episode.detector = std::string(fields[0]);
    if (fields[1] == "s1") {
      episode.direction = FlagDirection::kS1;
    } else if (fields[1] == "s2") {
      episode.direction = FlagDirection::kS2;
    } else {
      return CsvError(source_name, line_number, 2,
                      absl::StrFormat("direction '%s' is not s1 or s2", fields[1]));
    }
    if (fields[2].empty()) return CsvError(source_name, line_number, 3, "empty flag name");
    episode.flag_name = std::string(fields[2]);
    if (absl::Status s = ParseCsvInterval(fields[3], fields[4], source_name, line_number, 4, &episode.start_ns,
                                          &episode.end_ns);
        !s.ok()) {
      return s;
    }
    episodes.push_back(std::move(episode));
  }
  return episodes;
}

absl::StatusOr<std::vector<AlarmEpisode>> ReadEpisodesCsv(const std::string& path) {
  absl::StatusOr<std::string> text = ReadTextFile(path);
  if (!text.ok()) return text.status();
  return ParseEpisodesCsv(*text, path);
}

absl::Status WriteEpisodesCsv(const std::vector<AlarmEpisode>& episodes, const std::string& path) {
  std::string text = "detector,direction,flag,start_ns,end_ns\n";
  for (size_t i = 0; i < episodes.size(); ++i) {
    const AlarmEpisode& episode = episodes[i];
    const std::string_view direction = DirectionName(episode.direction);
    if (direction.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("episodes[", i, "].direction: unknown value ",
                                                     static_cast<int>(episode.direction)));
    }
    for (const auto& [field, value] : {std::pair<std::string_view, const std::string&>{"detector", episode.detector},
                                       {"flag_name", episode.flag_name}}) {
      if (value.empty() || !IsWritableCsvCell(value)) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "episodes[%d].%s: '%s' cannot be a CSV cell (empty, or holds ',', ';', a line break "
            "or edge spaces)",
            i, field, value));
      }
    }
    if (episode.end_ns < episode.start_ns) {
      return absl::InvalidArgumentError(absl::StrCat("episodes[", i, "]: end_ns ", episode.end_ns,
                                                     " is before start_ns ", episode.start_ns));
    }
    absl::StrAppendFormat(&text, "%s,%s,%s,", episode.detector, direction, episode.flag_name);
    AppendCsvInt64(episode.start_ns, &text);
    text.push_back(',');
    AppendCsvInt64(episode.end_ns, &text);
    text.push_back('\n');
  }
  return WriteTextFileAtomically(path, text);
}

}  // namespace hotfire::formats
