#include "hotfire/eval/nab_score.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_format.h"

namespace hotfire::eval {
namespace {

constexpr int64_t kMaxNs = std::numeric_limits<int64_t>::max();

int64_t SaturatingAdd(int64_t a, int64_t b) {  // b >= 0
  return a > kMaxNs - b ? kMaxNs : a + b;
}

// tsad's "improved" scale evaluates its curve on this many points.
constexpr int kSkabDetalization = 1000;

}  // namespace

std::vector<NabProfile> DefaultNabProfiles() {
  return {{"standard", 1.0, -0.11, -1.0}, {"low_fp", 1.0, -0.22, -1.0}, {"low_fn", 1.0, -0.11, -2.0}};
}

absl::Status ValidateNabProfiles(const std::vector<NabProfile>& profiles) {
  if (profiles.empty()) return absl::InvalidArgumentError("nab_profiles: must not be empty");
  std::vector<std::string> seen;
  for (size_t i = 0; i < profiles.size(); ++i) {
    const NabProfile& p = profiles[i];
    if (p.name.empty()) return absl::InvalidArgumentError(absl::StrFormat("nab_profiles[%d].name: must not be empty", i));
    if (std::find(seen.begin(), seen.end(), p.name) != seen.end()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("nab_profiles[%d].name: must be unique, got '%s' twice", i, p.name));
    }
    seen.push_back(p.name);
    if (!std::isfinite(p.a_tp) || !(p.a_tp > 0.0)) {
      return absl::InvalidArgumentError(absl::StrFormat("nab_profiles[%d].a_tp: must be finite and > 0, got %g", i, p.a_tp));
    }
    if (!std::isfinite(p.a_fp) || !(p.a_fp <= 0.0)) {
      return absl::InvalidArgumentError(absl::StrFormat("nab_profiles[%d].a_fp: must be finite and <= 0, got %g", i, p.a_fp));
    }
    if (!std::isfinite(p.a_fn) || !(p.a_fn < 0.0)) {
      return absl::InvalidArgumentError(absl::StrFormat("nab_profiles[%d].a_fn: must be finite and < 0, got %g", i, p.a_fn));
    }
  }
  return absl::OkStatus();
}

std::vector<NabWindow> MakeNabWindows(std::vector<int64_t> changepoints_ns, int64_t window_ns) {
  std::sort(changepoints_ns.begin(), changepoints_ns.end());
  changepoints_ns.erase(std::unique(changepoints_ns.begin(), changepoints_ns.end()), changepoints_ns.end());
  std::vector<NabWindow> windows;
  windows.reserve(changepoints_ns.size());
  for (int64_t c : changepoints_ns) {
    NabWindow w{.changepoint_ns = c, .start_ns = c, .end_ns = SaturatingAdd(c, window_ns), .start_open = false};
    // SKAB's "cut right window": the later window starts where the earlier one ends.
    if (!windows.empty() && windows.back().end_ns >= w.start_ns) {
      w.start_ns = windows.back().end_ns;
      w.start_open = true;
    }
    windows.push_back(w);
  }
  return windows;
}

double NabTruePositiveScore(double relative_position, const NabProfile& profile, NabScoreFunction function) {
  const double p = std::clamp(relative_position, 0.0, 1.0);
  switch (function) {
    case NabScoreFunction::kSkab: {
      const int k = std::min(static_cast<int>(std::floor(p * kSkabDetalization)), kSkabDetalization - 1);
      const double x = -std::numbers::pi / 2 + k * std::numbers::pi / (kSkabDetalization - 1);
      const double half_span = (profile.a_tp - profile.a_fp) / 2;
      return half_span * (1.0 - std::tanh(x) / std::tanh(std::numbers::pi / 2)) + profile.a_fp;
    }
    case NabScoreFunction::kNabSigmoid: {
      const double y = p - 1.0;  // NAB's position relative to the window's end, in [-1, 0]
      return profile.a_tp * (2.0 / (1.0 + std::exp(5.0 * y)) - 1.0);
    }
  }
  return 0.0;
}

double NabProfileScore::Normalized() const {
  if (perfect_score == null_score) return std::numeric_limits<double>::quiet_NaN();
  return 100.0 * (raw - null_score) / (perfect_score - null_score);
}

NabResult ScoreNab(const std::vector<NabWindow>& windows, std::vector<int64_t> detections_ns,
                   const std::vector<NabProfile>& profiles, NabScoreFunction function) {
  std::sort(detections_ns.begin(), detections_ns.end());
  NabResult result;
  result.windows = static_cast<int64_t>(windows.size());
  // Relative position of the first detection in each window, or -1 when none.
  std::vector<double> first_position(windows.size(), -1.0);
  size_t w = 0;
  for (int64_t d : detections_ns) {
    // Windows are disjoint and sorted, with increasing ends: skip those that end before d.
    while (w < windows.size() && windows[w].end_ns < d) ++w;
    if (w == windows.size() || !windows[w].Contains(d)) {
      ++result.false_positives;
      continue;
    }
    if (first_position[w] >= 0.0) {
      ++result.ignored_detections;
      continue;
    }
    const NabWindow& win = windows[w];
    const double width = static_cast<double>(win.end_ns - win.start_ns);
    first_position[w] = width > 0.0 ? static_cast<double>(d - win.start_ns) / width : 0.0;
  }
  for (double p : first_position) {
    if (p >= 0.0) {
      ++result.true_positives;
    } else {
      ++result.false_negatives;
    }
  }
  result.profiles.reserve(profiles.size());
  for (const NabProfile& profile : profiles) {
    NabProfileScore score{.profile = profile.name};
    for (double p : first_position) {
      score.raw += p >= 0.0 ? NabTruePositiveScore(p, profile, function) : profile.a_fn;
    }
    score.raw += profile.a_fp * static_cast<double>(result.false_positives);
    score.null_score = profile.a_fn * static_cast<double>(result.windows);
    score.perfect_score = profile.a_tp * static_cast<double>(result.windows);
    result.profiles.push_back(std::move(score));
  }
  return result;
}

absl::Status AccumulateNab(const NabResult& other, NabResult* total) {
  if (total->profiles.empty()) {
    for (const NabProfileScore& p : other.profiles) total->profiles.push_back({.profile = p.profile});
  }
  if (other.profiles.size() != total->profiles.size()) {
    return absl::InvalidArgumentError(absl::StrFormat("nab profiles: cannot pool %d profiles into %d",
                                                      other.profiles.size(), total->profiles.size()));
  }
  for (size_t i = 0; i < other.profiles.size(); ++i) {
    if (other.profiles[i].profile != total->profiles[i].profile) {
      return absl::InvalidArgumentError(absl::StrFormat("nab profiles[%d]: cannot pool '%s' into '%s'", i,
                                                        other.profiles[i].profile, total->profiles[i].profile));
    }
  }
  total->windows += other.windows;
  total->true_positives += other.true_positives;
  total->false_negatives += other.false_negatives;
  total->false_positives += other.false_positives;
  total->ignored_detections += other.ignored_detections;
  for (size_t i = 0; i < other.profiles.size(); ++i) {
    total->profiles[i].raw += other.profiles[i].raw;
    total->profiles[i].null_score += other.profiles[i].null_score;
    total->profiles[i].perfect_score += other.profiles[i].perfect_score;
  }
  return absl::OkStatus();
}

}  // namespace hotfire::eval
