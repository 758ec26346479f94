// "Did you mean ...?" for the `hotfire` command line: the known name closest to a mistyped one.
//
// Closeness is hotfire::cmdline's edit distance and allowance (cmdline/include/hotfire/cmdline/
// suggest.h, shared with the daemons); this adds the rule for the old prefixed flag names. Pure
// functions; thread-safe.
#ifndef HOTFIRE_CLIENTS_CLI_SUGGEST_H_
#define HOTFIRE_CLIENTS_CLI_SUGGEST_H_

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace hotfire::cli {

// The known name a person most likely meant by `typed`, or nullopt when none is close: the
// nearest within cmdline::MaxSuggestionDistance(typed) edits (ties: the first in `known`); else a known name that `typed` ends with after a '_' (so the old prefixed flags
// `eval_format` and `sim_duration_s` suggest `format` and `duration_s`). `typed` equal to a known
// name is not a typo: nullopt.
std::optional<std::string> Suggest(std::string_view typed, const std::vector<std::string>& known);

}  // namespace hotfire::cli

#endif  // HOTFIRE_CLIENTS_CLI_SUGGEST_H_
