// The oracle of the fuzz targets: a broken invariant prints which one and aborts, which libFuzzer
// reports as a crash and saves the input. Header-only, for the targets in this folder.
#ifndef HOTFIRE_FUZZ_FUZZ_REQUIRE_H_
#define HOTFIRE_FUZZ_FUZZ_REQUIRE_H_

#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace hotfire::fuzz {

// `detail` (e.g. the two statuses that differ) is printed with `what` to make the report readable.
inline void Require(bool condition, const char* target, const char* what, std::string_view detail = {}) {
  if (condition) return;
  std::fprintf(stderr, "%s: invariant broken: %s\n", target, what);
  if (!detail.empty()) std::fprintf(stderr, "%.*s\n", static_cast<int>(detail.size()), detail.data());
  std::abort();
}

}  // namespace hotfire::fuzz

#endif  // HOTFIRE_FUZZ_FUZZ_REQUIRE_H_
