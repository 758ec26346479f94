#include "hotfire/cmdline/suggest.h"

#include <algorithm>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::cmdline {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

struct DistanceCase {
  const char* a;
  const char* b;
  int distance;  // counted by hand
};

std::ostream& operator<<(std::ostream& out, const DistanceCase& c) {
  return out << "\"" << c.a << "\" -> \"" << c.b << "\": " << c.distance;
}

// The optimal-string-alignment distance straight from its recursive definition (exponential:
// short strings only), an independent reference for the three-row dynamic programme.
int NaiveDistance(const std::string& a, const std::string& b, size_t i, size_t j) {
  if (i == 0) return static_cast<int>(j);
  if (j == 0) return static_cast<int>(i);
  int best = std::min({NaiveDistance(a, b, i - 1, j) + 1, NaiveDistance(a, b, i, j - 1) + 1,
                          NaiveDistance(a, b, i - 1, j - 1) + (a[i - 1] == b[j - 1] ? 0 : 1)});
  if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
    best = std::min(best, NaiveDistance(a, b, i - 2, j - 2) + 1);
  }
  return best;
}

TEST(EditDistanceNaiveTest, EqualsTheRecursiveDefinitionOnRandomShortStrings) {
  std::mt19937 random(14);
  std::uniform_int_distribution<int> length(0, 7), letter(0, 3);  // 4 letters: many coincidences and swaps
  for (int trial = 0; trial < 2000; ++trial) {
    std::string a(length(random), 'a'), b(length(random), 'a');
    for (char& c : a) c = static_cast<char>('a' + letter(random));
    for (char& c : b) c = static_cast<char>('a' + letter(random));
    ASSERT_EQ(EditDistance(a, b), NaiveDistance(a, b, a.size(), b.size())) << "'" << a << "' vs '" << b << "'";
    ASSERT_EQ(EditDistance(a, b), EditDistance(b, a)) << "'" << a << "' vs '" << b << "'";
  }
}

class EditDistanceTest : public ::testing::TestWithParam<DistanceCase> {};

TEST_P(EditDistanceTest, MatchesTheHandCountedEdits) {
  const DistanceCase& c = GetParam();
  EXPECT_EQ(EditDistance(c.a, c.b), c.distance) << c.a << " -> " << c.b;
  EXPECT_EQ(EditDistance(c.b, c.a), c.distance) << "symmetric: " << c.b << " -> " << c.a;
}

INSTANTIATE_TEST_SUITE_P(
    HandCounted, EditDistanceTest,
    ::testing::Values(DistanceCase{"", "", 0},                  // nothing to do
                      DistanceCase{"", "abc", 3},               // three insertions
                      DistanceCase{"listen", "listen", 0},
                      DistanceCase{"kitten", "sitting", 3},     // k->s, e->i, +g
                      DistanceCase{"flaw", "lawn", 2},          // -f, +n
                      DistanceCase{"ab", "ba", 1},              // one swap
                      DistanceCase{"tiemout_s", "timeout_s", 1},  // e,m swapped
                      DistanceCase{"ca", "abc", 3},             // OSA: no edit of a swapped pair (Damerau: 2)
                      DistanceCase{"drain_timeout", "drain_timeout_s", 2},  // +_, +s
                      DistanceCase{"keepalive_time", "keepalive_s", 4},     // t->s, -i, -m, -e
                      DistanceCase{"tls_cert", "tls_key", 3}),              // c->k, r->y, -t
    [](const ::testing::TestParamInfo<DistanceCase>& info) { return "Case" + std::to_string(info.index); });

TEST(MaxSuggestionDistanceTest, IsTwoForShortWordsAndAThirdOfLongOnes) {
  EXPECT_EQ(MaxSuggestionDistance(""), 2);
  EXPECT_EQ(MaxSuggestionDistance("addr"), 2);
  EXPECT_EQ(MaxSuggestionDistance("keepalive_time"), 4);  // 14 / 3
}

TEST(ClosestMatchesTest, SuggestsTheRenamedFlagForItsOldName) {
  const std::vector<std::string> flags = {"drain_timeout_s", "idle_timeout_s", "keepalive_s", "keepalive_timeout_s"};
  EXPECT_THAT(ClosestMatches("drain_timeout", flags), ElementsAre("drain_timeout_s"));
  // keepalive_s at 4, keepalive_timeout_s at 5 (+o, +u, +t, +_, +s): beyond 14 / 3 = 4.
  EXPECT_THAT(ClosestMatches("keepalive_time", flags), ElementsAre("keepalive_s"));
}

TEST(ClosestMatchesTest, OrdersByDistanceThenByTheCandidatesOrder) {
  // "tls_cer": tls_cert 1 (+t); tls_key 2 (c->k, r->y) and tls_ca 2 (e->a, -r), in the given
  // order; listen 6 (beyond max(2, 7 / 3) = 2).
  EXPECT_THAT(ClosestMatches("tls_cer", {"listen", "tls_key", "tls_ca", "tls_cert"}),
              ElementsAre("tls_cert", "tls_key", "tls_ca"));
  // Equal distances keep the given order: "a" is 1 from both "ab" and "b".
  EXPECT_THAT(ClosestMatches("a", {"b", "ab"}), ElementsAre("b", "ab"));
}

TEST(ClosestMatchesTest, StopsAtMaxResultsAndDropsDuplicates) {
  EXPECT_THAT(ClosestMatches("x", {"xa", "xa", "xb", "xc", "xd"}, 2), ElementsAre("xa", "xb"));
}

TEST(ClosestMatchesTest, SaysNothingForAnExactMatchOrANameFarFromEveryCandidate) {
  EXPECT_THAT(ClosestMatches("listen", {"listen", "listen_s"}), IsEmpty());
  EXPECT_THAT(ClosestMatches("frobnicate", {"listen", "tenants"}), IsEmpty());
}

}  // namespace
}  // namespace hotfire::cmdline
