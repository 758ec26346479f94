// "Did you mean ...?" for the `hotfire` command line: the known name closest to a mistyped one.
//
// Closeness is the optimal-string-alignment edit distance (insertions, deletions, substitutions
// and swaps of two neighbouring characters, each costing 1), compared case-sensitively. Pure
// functions; thread-safe.
#ifndef HOTFIRE_CLIENTS_CLI_SUGGEST_H_
#define HOTFIRE_CLIENTS_CLI_SUGGEST_H_

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace hotfire::cli {

// The number of single-character edits (insert, delete, substitute, swap two neighbours) that
// turn `a` into `b`. EditDistance("recodring", "recording") == 1.
size_t EditDistance(std::string_view a, std::string_view b);

// The known name a person most likely meant by `typed`, or nullopt when none is close: the
// nearest by EditDistance if it is at most max(1, min(3, size/3)) edits away (ties: the first in
// `known`); else a known name that `typed` ends with after a '_' (so the old prefixed flags
// `eval_format` and `sim_duration_s` suggest `format` and `duration_s`). `typed` equal to a known
// name is not a typo: nullopt.
std::optional<std::string> Suggest(std::string_view typed, const std::vector<std::string>& known);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_SUGGEST_H_
