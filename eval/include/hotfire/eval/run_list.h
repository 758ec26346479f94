// The runs one evaluation pools: the list file `hotfire evaluate --runs LIST.txt` reads.
//
// Format, one run per line:
//     recording labels episodes [changepoints]
// three or four paths separated by spaces or tabs: the recording CSV (its sample times are the
// time axis), the labels CSV, the episodes CSV written by `hotfire detect`, and optionally a
// labels CSV whose fault labels' starts and ends are NAB's changepoints instead of the labels'
// (SKAB's changepoint column, as scripts/skab_report.py writes it). '#' starts a comment that
// runs to the end of the line; empty and comment-only lines are skipped. A relative path is
// relative to the directory holding the list file, so a list can travel with its runs. Paths
// cannot hold spaces, tabs or '#'. CR before LF is accepted.
//
// Errors are InvalidArgumentError "<list file>:<line>: <what>" with a 1-based line. Parsing is a
// pure function of its arguments (no file is opened or checked): thread-safe.
#ifndef HOTFIRE_EVAL_RUN_LIST_H_
#define HOTFIRE_EVAL_RUN_LIST_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace hotfire::eval {

struct RunFiles {
  std::string name;          // how reports name the run: the recording as written, or its folder
  std::string source;        // where the run was listed, "<list file>:<line>" or the folder
  std::string recording;
  std::string labels;
  std::string episodes;
  std::string changepoints;  // empty: NAB's changepoints come from `labels`

  friend bool operator==(const RunFiles&, const RunFiles&) = default;
};

// The runs of a list file's `text`, in line order; `list_path` names the file in errors and
// anchors relative paths. InvalidArgumentError for a line with fewer than 3 or more than 4 paths
// ("runs.txt:3: expected 3 or 4 paths (recording labels episodes [changepoints]), got 2") or a
// list without any run ("runs.txt: no runs (every line is empty or a comment)").
absl::StatusOr<std::vector<RunFiles>> ParseRunList(std::string_view text, const std::string& list_path);

}  // namespace hotfire::eval

#endif  // HOTFIRE_EVAL_RUN_LIST_H_
