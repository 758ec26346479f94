#include "evaluate_runs.h"

#include "recording_input.h"

#include <algorithm>
#include <filesystem>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "hotfire/formats/episodes_csv.h"
#include "hotfire/formats/labels_csv.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::cli {

namespace fs = std::filesystem;

absl::Status RunError(const eval::RunFiles& files, const absl::Status& status) {
  return absl::Status(status.code(), absl::StrCat("run '", files.name, "' (", files.source, "): ", status.message()));
}

absl::StatusOr<std::vector<eval::RunFiles>> ReadRunList(const std::string& path) {
  absl::StatusOr<std::string> text = formats::ReadTextFile(path);
  if (!text.ok()) return absl::Status(text.status().code(), absl::StrCat("--runs: ", text.status().message()));
  return eval::ParseRunList(*text, path);
}

absl::StatusOr<std::vector<eval::RunFiles>> ListRunFolder(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return absl::NotFoundError(absl::StrCat("--runs_dir: '", dir, "' is not a folder"));
  std::vector<fs::path> folders;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_directory()) folders.push_back(entry.path());
  }
  if (ec) return absl::NotFoundError(absl::StrCat("--runs_dir: cannot list '", dir, "': ", ec.message()));
  // Name order, so that the output does not depend on the file system's listing order.
  std::sort(folders.begin(), folders.end());
  std::vector<eval::RunFiles> runs;
  for (const fs::path& folder : folders) {
    const bool any = fs::exists(folder / kRunRecording) || fs::exists(folder / kRunLabels) ||
                     fs::exists(folder / kRunEpisodes);
    if (!any) continue;
    for (const char* required : {kRunRecording, kRunLabels, kRunEpisodes}) {
      if (!fs::exists(folder / required)) {
        return absl::InvalidArgumentError(absl::StrCat("run '", folder.filename().string(), "' (", folder.string(),
                                                       "): no ", required, " (a run folder holds ", kRunRecording,
                                                       ", ", kRunLabels, " and ", kRunEpisodes, ")"));
      }
    }
    eval::RunFiles run{.name = folder.filename().string(),
                       .source = folder.string(),
                       .recording = (folder / kRunRecording).string(),
                       .labels = (folder / kRunLabels).string(),
                       .episodes = (folder / kRunEpisodes).string(),
                       .changepoints = ""};
    if (fs::exists(folder / kRunChangepoints)) run.changepoints = (folder / kRunChangepoints).string();
    runs.push_back(std::move(run));
  }
  if (runs.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("--runs_dir: no run in '", dir, "' (no subfolder holds ",
                                                   kRunRecording, ", ", kRunLabels, " and ", kRunEpisodes, ")"));
  }
  return runs;
}

absl::StatusOr<RunInputs> ReadRunInputs(const eval::RunFiles& files) {
  RunInputs run;
  run.files = files;
  absl::StatusOr<Labels> labels = formats::ReadLabelsCsv(files.labels);
  if (!labels.ok()) return RunError(files, labels.status());
  run.labels = *std::move(labels);
  if (!files.changepoints.empty()) {
    absl::StatusOr<Labels> changepoints = formats::ReadLabelsCsv(files.changepoints);
    if (!changepoints.ok()) return RunError(files, changepoints.status());
    run.changepoints = *std::move(changepoints);
  }
  absl::StatusOr<std::vector<formats::AlarmEpisode>> episodes = formats::ReadEpisodesCsv(files.episodes);
  if (!episodes.ok()) return RunError(files, episodes.status());
  for (const formats::AlarmEpisode& e : *episodes) run.episodes[e.detector].push_back({e.start_ns, e.end_ns});
  return run;
}

absl::StatusOr<std::vector<int64_t>> ReadRunSampleTimes(const eval::RunFiles& files, const std::string& timezone) {
  absl::StatusOr<Recording> recording = ReadWholeRecordingFile(files.recording, timezone);
  if (!recording.ok()) return RunError(files, recording.status());
  return std::move(recording->time_ns);
}

}  // namespace hotfire::cli
