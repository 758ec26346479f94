#include "suggest.h"

#include <algorithm>

#include "hotfire/cmdline/suggest.h"

namespace hotfire::cli {

std::optional<std::string> Suggest(std::string_view typed, const std::vector<std::string>& known) {
  if (std::find(known.begin(), known.end(), typed) != known.end()) return std::nullopt;
  const std::vector<std::string> nearest = cmdline::ClosestMatches(typed, known, /*max_results=*/1);
  if (!nearest.empty()) return nearest.front();
  for (size_t underscore = typed.find('_'); underscore != std::string_view::npos;
       underscore = typed.find('_', underscore + 1)) {
    const std::string_view rest = typed.substr(underscore + 1);
    if (std::find(known.begin(), known.end(), rest) != known.end()) return std::string(rest);
  }
  return std::nullopt;
}

}  // namespace hotfire::cli
