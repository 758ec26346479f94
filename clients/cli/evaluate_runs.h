// `hotfire evaluate --runs LIST.txt | --runs_dir DIR`: finding the runs and reading their files.
//
// A run is a recording (its sample times only), its labels, the episodes `hotfire detect` wrote
// for it and, optionally, separate NAB changepoint labels (eval/run_list.h). Every error names
// the run and the file: "run 'a' (runs.txt:3): <the reader's message, which names the file>".
// Functions do file I/O; thread-compatible.
#ifndef HOTFIRE_CLIENTS_CLI_EVALUATE_RUNS_H_
#define HOTFIRE_CLIENTS_CLI_EVALUATE_RUNS_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "hotfire/eval/episode.h"
#include "hotfire/eval/run_list.h"
#include "hotfire/labels.h"

namespace hotfire::cli {

// The file names a run folder holds: what `hotfire simulate --out_dir` and `hotfire detect
// --out_dir` write, pointed at the same folder.
inline constexpr char kRunRecording[] = "recording.csv";
inline constexpr char kRunLabels[] = "labels.csv";
inline constexpr char kRunEpisodes[] = "episodes.csv";
inline constexpr char kRunChangepoints[] = "changepoints.csv";  // optional

// The runs of a list file (eval::ParseRunList). NotFoundError naming the list when it cannot be
// read.
absl::StatusOr<std::vector<eval::RunFiles>> ReadRunList(const std::string& path);

// The runs of a folder: each immediate subfolder holding any of recording.csv, labels.csv and
// episodes.csv is one run named after the subfolder, in name order, and must hold all three
// (InvalidArgumentError naming the subfolder and the missing file); changepoints.csv is used
// when present. Other subfolders and files are ignored. InvalidArgumentError when there is no
// run, NotFoundError when `dir` is not a folder.
absl::StatusOr<std::vector<eval::RunFiles>> ListRunFolder(const std::string& dir);

// A run's small files, read first so that the detectors of every run are known before any
// recording is read.
struct RunInputs {
  eval::RunFiles files;
  Labels labels;
  std::optional<Labels> changepoints;
  std::map<std::string, std::vector<eval::Episode>> episodes;  // by detector; direction ignored
};

absl::StatusOr<RunInputs> ReadRunInputs(const eval::RunFiles& files);

// The recording's sample times (its channels are not kept).
absl::StatusOr<std::vector<int64_t>> ReadRunSampleTimes(const eval::RunFiles& files, const std::string& timezone);

// `status` with its message prefixed by "run '<name>' (<source>): ".
absl::Status RunError(const eval::RunFiles& files, const absl::Status& status);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_EVALUATE_RUNS_H_
