#include "hotfire/eval/run_list.h"

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"

namespace hotfire::eval {
namespace {

// `path` as written when absolute, else joined to the list file's directory (lexically: the
// files are opened, and their absence reported, by whoever reads the run).
std::string Resolve(absl::string_view path, const std::filesystem::path& base) {
  const std::filesystem::path p(std::string(path.data(), path.size()));
  if (p.is_absolute() || base.empty()) return p.string();
  return (base / p).lexically_normal().string();
}

}  // namespace

absl::StatusOr<std::vector<RunFiles>> ParseRunList(std::string_view text, const std::string& list_path) {
  const std::filesystem::path base = std::filesystem::path(list_path).parent_path();
  std::vector<RunFiles> runs;
  int64_t line_number = 0;
  for (absl::string_view line : absl::StrSplit(absl::string_view(text.data(), text.size()), '\n')) {
    ++line_number;
    if (const size_t hash = line.find('#'); hash != absl::string_view::npos) line = line.substr(0, hash);
    const std::vector<absl::string_view> fields = absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    if (fields.empty()) continue;
    if (fields.size() < 3 || fields.size() > 4) {
      return absl::InvalidArgumentError(absl::StrCat(list_path, ":", line_number,
                                                     ": expected 3 or 4 paths (recording labels episodes "
                                                     "[changepoints]), got ",
                                                     fields.size()));
    }
    RunFiles run;
    run.name = std::string(fields[0]);
    run.source = absl::StrCat(list_path, ":", line_number);
    run.recording = Resolve(fields[0], base);
    run.labels = Resolve(fields[1], base);
    run.episodes = Resolve(fields[2], base);
    if (fields.size() == 4) run.changepoints = Resolve(fields[3], base);
    runs.push_back(std::move(run));
  }
  if (runs.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(list_path, ": no runs (every line is empty or a comment)"));
  }
  return runs;
}

}  // namespace hotfire::eval
