#include "suggest.h"

#include <algorithm>
#include <limits>

namespace hotfire::cli {

size_t EditDistance(std::string_view a, std::string_view b) {
  // d[i][j]: distance between a's first i and b's first j characters; three rows suffice for the
  // swap, which looks two rows back.
  const size_t n = a.size(), m = b.size();
  std::vector<size_t> two_back(m + 1), previous(m + 1), current(m + 1);
  for (size_t j = 0; j <= m; ++j) previous[j] = j;
  for (size_t i = 1; i <= n; ++i) {
    current[0] = i;
    for (size_t j = 1; j <= m; ++j) {
      const size_t substitution = previous[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      current[j] = std::min({previous[j] + 1, current[j - 1] + 1, substitution});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        current[j] = std::min(current[j], two_back[j - 2] + 1);
      }
    }
    std::swap(two_back, previous);
    std::swap(previous, current);
  }
  return previous[m];
}

std::optional<std::string> Suggest(std::string_view typed, const std::vector<std::string>& known) {
  if (std::find(known.begin(), known.end(), typed) != known.end()) return std::nullopt;
  const size_t allowed = std::max<size_t>(1, std::min<size_t>(3, typed.size() / 3));
  size_t best = std::numeric_limits<size_t>::max();
  const std::string* best_name = nullptr;
  for (const std::string& name : known) {
    const size_t d = EditDistance(typed, name);
    if (d < best) {
      best = d;
      best_name = &name;
    }
  }
  if (best_name != nullptr && best <= allowed) return *best_name;
  for (size_t underscore = typed.find('_'); underscore != std::string_view::npos;
       underscore = typed.find('_', underscore + 1)) {
    const std::string_view rest = typed.substr(underscore + 1);
    if (std::find(known.begin(), known.end(), rest) != known.end()) return std::string(rest);
  }
  return std::nullopt;
}

}  // namespace hotfire::cli
