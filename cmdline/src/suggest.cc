#include "hotfire/cmdline/suggest.h"

#include <algorithm>
#include <utility>

namespace hotfire::cmdline {

int EditDistance(std::string_view a, std::string_view b) {
  // Three rows of the dynamic-programming table: the swap of adjacent bytes looks two rows back.
  const size_t m = b.size();
  std::vector<int> before(m + 1), previous(m + 1), current(m + 1);
  for (size_t j = 0; j <= m; ++j) previous[j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    current[0] = static_cast<int>(i);
    for (size_t j = 1; j <= m; ++j) {
      const int substitution = previous[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      int best = std::min({previous[j] + 1, current[j - 1] + 1, substitution});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) best = std::min(best, before[j - 2] + 1);
      current[j] = best;
    }
    std::swap(before, previous);
    std::swap(previous, current);
  }
  return previous[m];
}

int MaxSuggestionDistance(std::string_view typed) { return std::max(2, static_cast<int>(typed.size() / 3)); }

std::vector<std::string> ClosestMatches(std::string_view typed, const std::vector<std::string>& candidates,
                                        int max_results) {
  const int limit = MaxSuggestionDistance(typed);
  std::vector<std::pair<int, size_t>> near;  // (distance, index in candidates)
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i] == typed) return {};
    const int d = EditDistance(typed, candidates[i]);
    if (d <= limit) near.emplace_back(d, i);
  }
  std::stable_sort(near.begin(), near.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::string> out;
  for (const auto& [distance, index] : near) {
    if (static_cast<int>(out.size()) >= max_results) break;
    if (std::find(out.begin(), out.end(), candidates[index]) == out.end()) out.push_back(candidates[index]);
  }
  return out;
}

}  // namespace hotfire::cmdline
