// `hotfire simulate`: writes a simulated run of the water-cooling section (sim/scenario.h):
// <out_dir>/recording.csv (p_in, p_out, q, t_in, t_out in SI units), <out_dir>/labels.csv and
// <out_dir>/truth.csv (true_leak_kg_s, true_c, true_p2_pa per sample). With no --sim_* flags it
// is the reference run: 60 s at 1000 Hz, a 0.5% leak from 37 s to 48.5 s, stop at 56 s.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "cli_flags.h"
#include "commands.h"
#include "hotfire/formats/labels_csv.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/sim/scenario.h"

namespace {
const hotfire::sim::ScenarioOptions kReference;  // the flags' defaults are the reference run
constexpr double kPaPerBar = 1e5;
}  // namespace

ABSL_FLAG(double, sim_duration_s, kReference.duration_s, "length of the simulated run, s");
ABSL_FLAG(double, sim_sample_rate_hz, kReference.sample_rate_hz, "sample rate of the recording, Hz");
ABSL_FLAG(double, sim_leak_fraction, kReference.leak_fraction,
          "leak flow as a fraction of the outlet flow, in [0, 0.2]; 0: a fault-free run");
ABSL_FLAG(double, sim_leak_onset_s, kReference.leak_onset_s, "time the leak starts opening, s");
ABSL_FLAG(double, sim_leak_end_s, kReference.leak_end_s, "time the leak has closed again, s");
ABSL_FLAG(double, sim_noise_scale, kReference.noise_scale,
          "multiplies every sensor noise std; 0: noise-free readings");
ABSL_FLAG(double, sim_setpoint_bar, kReference.setpoint_pa / kPaPerBar,
          "steady supply (inlet) pressure set-point, bar absolute");
ABSL_FLAG(double, sim_outlet_area_scale, kReference.outlet_area_scale,
          "scales the outlet orifice area: moves the flow / outlet-pressure operating point");
ABSL_FLAG(std::string, sim_setpoint_changes, "",
          "set-point changes as time_s:bar pairs, e.g. \"20:50,28:60\" (each ramps over 1 s)");
ABSL_FLAG(double, sim_stop_s, kReference.stop_time_s, "time of the stop command, s");

namespace hotfire::cli {
namespace {

absl::StatusOr<std::vector<sim::SetpointChange>> ParseSetpointChanges(absl::string_view text) {
  std::vector<sim::SetpointChange> changes;
  if (text.empty()) return changes;
  for (absl::string_view item : absl::StrSplit(text, ',')) {
    std::vector<absl::string_view> parts = absl::StrSplit(item, ':');
    double time_s = 0.0, bar = 0.0;
    if (parts.size() != 2 || !absl::SimpleAtod(parts[0], &time_s) ||
        !absl::SimpleAtod(parts[1], &bar)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--sim_setpoint_changes: expected time_s:bar pairs separated by commas, got '", item, "'"));
    }
    changes.push_back({time_s, bar * kPaPerBar});
  }
  return changes;
}

absl::StatusOr<sim::ScenarioOptions> OptionsFromFlags() {
  sim::ScenarioOptions o;
  o.duration_s = absl::GetFlag(FLAGS_sim_duration_s);
  o.sample_rate_hz = absl::GetFlag(FLAGS_sim_sample_rate_hz);
  o.seed = absl::GetFlag(FLAGS_seed);
  o.leak_fraction = absl::GetFlag(FLAGS_sim_leak_fraction);
  o.leak_onset_s = absl::GetFlag(FLAGS_sim_leak_onset_s);
  o.leak_end_s = absl::GetFlag(FLAGS_sim_leak_end_s);
  o.noise_scale = absl::GetFlag(FLAGS_sim_noise_scale);
  o.setpoint_pa = absl::GetFlag(FLAGS_sim_setpoint_bar) * kPaPerBar;
  o.outlet_area_scale = absl::GetFlag(FLAGS_sim_outlet_area_scale);
  o.stop_time_s = absl::GetFlag(FLAGS_sim_stop_s);
  absl::StatusOr<std::vector<sim::SetpointChange>> changes =
      ParseSetpointChanges(absl::GetFlag(FLAGS_sim_setpoint_changes));
  if (!changes.ok()) return changes.status();
  o.setpoint_changes = *std::move(changes);
  if (absl::Status s = sim::ValidateScenario(o); !s.ok()) return s;
  return o;
}

Recording TruthRecording(const sim::SimulatedRun& run) {
  Recording truth;
  truth.channel_names = {"true_leak_kg_s", "true_c", "true_p2_pa"};
  truth.time_ns = run.recording.time_ns;
  truth.columns = {run.true_leak_kg_s, run.true_c, run.true_p2};
  return truth;
}

}  // namespace

int SimulateCommand(const std::vector<std::string>& args) {
  if (!args.empty()) {
    std::fprintf(stderr, "hotfire simulate: unexpected argument '%s' (everything is a --flag)\n",
                 args[0].c_str());
    return 2;
  }
  const std::string out_dir = absl::GetFlag(FLAGS_out_dir);
  if (out_dir.empty()) {
    std::fprintf(stderr, "hotfire simulate: --out_dir is required\n");
    return 2;
  }
  absl::StatusOr<sim::ScenarioOptions> options = OptionsFromFlags();
  if (!options.ok()) {
    std::fprintf(stderr, "hotfire simulate: %s\n", std::string(options.status().message()).c_str());
    return 2;
  }
  std::error_code error;
  std::filesystem::create_directories(out_dir, error);
  if (error) {
    std::fprintf(stderr, "hotfire simulate: cannot create --out_dir %s: %s\n", out_dir.c_str(),
                 error.message().c_str());
    return 1;
  }

  const bool quiet = absl::GetFlag(FLAGS_quiet);
  int last_decile = 0;
  auto progress = [&](double fraction) {
    const int decile = static_cast<int>(std::floor(fraction * 10.0));
    if (decile <= last_decile) return;
    last_decile = decile;
    std::fprintf(stderr, "hotfire simulate: %3d%% (%.1f of %.1f s simulated)\n", decile * 10,
                 fraction * options->duration_s, options->duration_s);
  };
  absl::StatusOr<sim::SimulatedRun> run =
      sim::Simulate(*options, quiet ? sim::ProgressCallback() : sim::ProgressCallback(progress));
  if (!run.ok()) {
    std::fprintf(stderr, "hotfire simulate: %s\n", run.status().ToString().c_str());
    return 1;
  }

  const std::string recording_path = (std::filesystem::path(out_dir) / "recording.csv").string();
  const std::string labels_path = (std::filesystem::path(out_dir) / "labels.csv").string();
  const std::string truth_path = (std::filesystem::path(out_dir) / "truth.csv").string();
  for (absl::Status s : {formats::WriteRecordingCsv(run->recording, recording_path),
                         formats::WriteLabelsCsv(run->labels, labels_path),
                         formats::WriteRecordingCsv(TruthRecording(*run), truth_path)}) {
    if (!s.ok()) {
      std::fprintf(stderr, "hotfire simulate: %s\n", s.ToString().c_str());
      return 1;
    }
  }

  std::string leak = "no leak";
  if (options->leak_fraction > 0.0) {
    leak = absl::StrCat("leak ", options->leak_fraction * 100.0, "% of the flow from ",
                        options->leak_onset_s, " s to ", options->leak_end_s, " s");
  }
  std::printf("simulated %lld samples (%g s at %g Hz, seed %llu, %s, %zu labels) into %s\n",
              static_cast<long long>(run->recording.size()), options->duration_s,
              options->sample_rate_hz, static_cast<unsigned long long>(options->seed),
              leak.c_str(), run->labels.size(), out_dir.c_str());
  return 0;
}

}  // namespace hotfire::cli
