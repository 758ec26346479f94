#include "hotfire/tune/candidate_evaluator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "hotfire/alarm_episode.h"

namespace hotfire::tune {

absl::StatusOr<DecisionReplay> DecisionReplay::Create(const DeltaConfig& delta, const CusumConfig& cusum) {
  absl::StatusOr<AdaptiveDelta> d = AdaptiveDelta::Create(delta);
  if (!d.ok()) return absl::InvalidArgumentError(absl::StrCat("delta.", d.status().message()));
  absl::StatusOr<Cusum> c = Cusum::Create(cusum);
  if (!c.ok()) return absl::InvalidArgumentError(absl::StrCat("cusum.", c.status().message()));
  return DecisionReplay(*std::move(d), *std::move(c));
}

bool DecisionReplay::FlagsFeedBack() const {
  return cusum_.config().restart_after_detection || delta_.config().freeze_while_flagged;
}

absl::StatusOr<Flags> EvaluateFlags(const ResidualSeries& series, const DeltaConfig& delta, const CusumConfig& cusum) {
  absl::StatusOr<DecisionReplay> replay = DecisionReplay::Create(delta, cusum);
  if (!replay.ok()) return replay.status();
  Flags flags;
  flags.s1.resize(series.size());
  flags.s2.resize(series.size());
  for (int64_t i = 0; i < series.size(); ++i) {
    const DecisionReplay::Decision d = replay->Step(series.use[i], series.residual[i], series.armed[i] != 0);
    flags.s1[i] = d.flag_s1;
    flags.s2[i] = d.flag_s2;
  }
  return flags;
}

absl::StatusOr<ExactRun> EvaluateExact(const ResidualSeries& series, const DeltaConfig& delta, const CusumConfig& cusum,
                                       bool keep_deltas) {
  absl::StatusOr<DecisionReplay> replay = DecisionReplay::Create(delta, cusum);
  if (!replay.ok()) return replay.status();
  EpisodeTracker up(0, FlagDirection::kS1, cusum.episode_merge_gap_ns);
  EpisodeTracker down(0, FlagDirection::kS2, cusum.episode_merge_gap_ns);
  std::vector<AlarmEvent> events;
  ExactRun run;
  for (int64_t i = 0; i < series.size(); ++i) {
    const DecisionReplay::Decision d = replay->Step(series.use[i], series.residual[i], series.armed[i] != 0);
    if (series.use[i] == SampleUse::kHeld) continue;  // the detector's trackers skip held samples
    up.Step(series.t_ns[i], d.flag_s1, &events);
    down.Step(series.t_ns[i], d.flag_s2, &events);
    if (d.monitoring) {
      ++run.monitoring_samples;
      if (keep_deltas) run.deltas.push_back(d.delta);
    }
  }
  for (const AlarmEvent& e : events) run.episodes += e.kind == AlarmEvent::Kind::kRaised;
  return run;
}

absl::StatusOr<FaultFreePass> FaultFreePass::Run(const ResidualSeries& series, const DeltaConfig& delta,
                                                 const CusumConfig& cusum, std::span<const double> lambdas,
                                                 std::span<const int64_t> positions) {
  absl::StatusOr<DecisionReplay> replay = DecisionReplay::Create(delta, cusum);
  if (!replay.ok()) return replay.status();
  if (replay->FlagsFeedBack()) {
    return absl::InvalidArgumentError(
        "cusum.restart_after_detection / delta.freeze_while_flagged: flags feed back, one pass per lambda is needed");
  }
  if (!std::is_sorted(lambdas.begin(), lambdas.end())) {
    return absl::InvalidArgumentError("lambdas: must be ascending");
  }
  FaultFreePass pass(series);
  const size_t levels = lambdas.size();
  // Up-crossings of each lambda level, as a difference array over the level index: a sample whose
  // level j (how many lambdas its S / delta exceeds) rises from j0 starts a run at j0 .. j-1.
  std::vector<int64_t> starts(levels + 1, 0);
  size_t level1 = 0, level2 = 0;
  auto level_of = [&](double s, double d) -> size_t {
    if (!(s > 0.0)) return 0;
    return static_cast<size_t>(std::lower_bound(lambdas.begin(), lambdas.end(), s / d) - lambdas.begin());
  };
  DecisionReplay::Decision previous{std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0, false, false, false};
  size_t next = 0;
  for (int64_t i = 0; i < series.size(); ++i) {
    while (next < positions.size() && positions[next] < i) ++next;
    const bool snapshot = next < positions.size() && positions[next] == i;
    if (snapshot) pass.snapshots_.push_back({i, *replay, previous});
    const DecisionReplay::Decision d = replay->Step(series.use[i], series.residual[i], series.armed[i] != 0);
    if (snapshot && !d.monitoring) pass.snapshots_.pop_back();
    if (series.use[i] == SampleUse::kHeld) continue;  // runs neither extend nor end
    previous = d;
    size_t j1 = 0, j2 = 0;
    if (d.monitoring) {
      ++pass.monitoring_samples_;
      j1 = level_of(d.s1, d.delta);
      j2 = level_of(d.s2, d.delta);
    }
    if (j1 > level1) {
      ++starts[level1];
      --starts[j1];
    }
    if (j2 > level2) {
      ++starts[level2];
      --starts[j2];
    }
    level1 = j1;
    level2 = j2;
  }
  pass.runs_.resize(levels);
  int64_t running = 0;
  for (size_t l = 0; l < levels; ++l) pass.runs_[l] = running += starts[l];
  return pass;
}

double FaultFreePass::Delay(int64_t injection, const DesignFault& fault, double lambda, int64_t horizon_samples) const {
  const Snapshot& snap = snapshots_[injection];
  if (snap.previous.monitoring &&
      (snap.previous.s1 > lambda * snap.previous.delta || snap.previous.s2 > lambda * snap.previous.delta)) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  DecisionReplay replay = snap.replay;
  const ResidualSeries& s = *series_;
  const int64_t start = snap.position;
  const int64_t end = std::min<int64_t>(s.size(), start + horizon_samples);
  const bool upward = fault.size > 0.0;
  for (int64_t i = start; i < end; ++i) {
    double r = s.residual[i];
    if (s.use[i] == SampleUse::kAvailable) {
      r += fault.shape == DesignFault::Shape::kStep
               ? fault.size
               : fault.size * (static_cast<double>(s.t_ns[i] - s.t_ns[start]) * 1e-9);
    }
    const DecisionReplay::Decision d = replay.Step(s.use[i], r, s.armed[i] != 0);
    if (!d.monitoring) continue;
    // The flag at `lambda`, as Cusum::Step computes it (the sums do not depend on lambda here).
    const double threshold = lambda * d.delta;
    if (upward ? d.s1 > threshold : d.s2 > threshold) return static_cast<double>(s.t_ns[i] - s.t_ns[start]) * 1e-9;
  }
  return std::numeric_limits<double>::infinity();
}

}  // namespace hotfire::tune
