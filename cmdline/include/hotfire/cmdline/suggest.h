// "Did you mean ...?" for a mistyped flag or command: the candidates closest to what was typed,
// by edit distance.
//
// Plain strings only (no flag library), so that any command-line parser can use it: the daemons'
// Abseil flags (hotfire/cmdline/daemon_flags.h) and the `hotfire` tool alike. Case-sensitive, by
// bytes. Thread-safe: pure functions.
#ifndef HOTFIRE_CMDLINE_SUGGEST_H_
#define HOTFIRE_CMDLINE_SUGGEST_H_

#include <string>
#include <string_view>
#include <vector>

namespace hotfire::cmdline {

// The optimal-string-alignment distance: the fewest single-byte insertions, deletions,
// substitutions and swaps of two adjacent bytes that turn `a` into `b`, no substring edited
// twice ("ca" -> "abc" is 3, not Damerau's 2). O(|a| * |b|) time, O(|b|) memory.
int EditDistance(std::string_view a, std::string_view b);

// The largest distance at which a candidate is still suggested for `typed`: max(2, |typed| / 3)
// bytes, so a short word is not "corrected" into an unrelated one and a long one may carry a
// few slips (a forgotten "_s" suffix is 2).
int MaxSuggestionDistance(std::string_view typed);

// The candidates nearest to `typed` within MaxSuggestionDistance(typed), nearest first, ties
// in the candidates' order, at most `max_results`, without duplicates. Empty when nothing is
// close, or when `typed` is itself a candidate.
std::vector<std::string> ClosestMatches(std::string_view typed, const std::vector<std::string>& candidates,
                                        int max_results = 3);

}  // namespace hotfire::cmdline

#endif  // HOTFIRE_CMDLINE_SUGGEST_H_
