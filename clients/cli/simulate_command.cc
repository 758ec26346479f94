// `hotfire simulate`: writes a simulated run of the water-cooling section (sim/scenario.h):
// <out_dir>/recording.csv (p_in, p_out, q, t_in, t_out in SI units), <out_dir>/labels.csv,
// <out_dir>/truth.csv (true_leak_kg_s, true_c, true_p2_pa per sample; plus true_inlet_area_scale
// and true_p_out_drift_pa when the run has a blockage or a sensor drift) and <out_dir>/circuit.json
// (the circuit's b = a^2/V, operating point, faults and commanded arming, to complete a run
// configuration). With only --out_dir (and --seed 1) it is the reference run: 60 s at 1000 Hz, a 0.5% leak
// from 37 s to 48.5 s, stop at 56 s; its recording, labels and truth are byte-identical to
// tests/data/reference_run/.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <limits>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "command_line.h"
#include "commands.h"
#include "hotfire/formats/labels_csv.h"
#include "hotfire/formats/recording_csv.h"
#include "hotfire/formats/json_writer.h"
#include "hotfire/sim/fluid_properties.h"
#include "hotfire/sim/scenario.h"

namespace {
const hotfire::sim::ScenarioOptions kReference;  // the flags' defaults are the reference run
constexpr double kPaPerBar = 1e5;
constexpr double kKindDefault = std::numeric_limits<double>::quiet_NaN();
}  // namespace

namespace hotfire::cli {
namespace {

constexpr double kDefaultBlockageFraction = 0.02;

// The command's flags. The fault's own values default to nan, "the kind's default", so that any
// value given is used (a default equal to some kind's value could not tell "given" from not).
struct SimulateFlags {
  std::string out_dir;
  uint64_t seed = 1;
  bool quiet = false;
  double duration_s = kReference.duration_s;
  double sample_rate_hz = kReference.sample_rate_hz;
  double leak_fraction = kReference.leak_fraction;
  double leak_onset_s = kReference.leak_onset_s;
  double leak_end_s = kReference.leak_end_s;
  double noise_scale = kReference.noise_scale;
  double setpoint_bar = kReference.setpoint_pa / kPaPerBar;
  double outlet_area_scale = kReference.outlet_area_scale;
  std::string setpoint_changes;
  double stop_s = kReference.stop_time_s;
  std::string fault = "leak";
  double fault_size = kKindDefault;
  double fault_onset_s = kKindDefault;
  double fault_end_s = kKindDefault;
  double fault_ramp_s = kKindDefault;
  double noise_burst_s = -1.0;
  double noise_burst_duration_s = 1.0;
  std::string noise_burst_channel = "p_out";
  double noise_burst_factor = 5.0;
  double cavity_volume_m3 = kReference.circuit.cavity_volume_m3;
  double heat_load_w = kReference.heat_load_w;
};

void AddFlags(CLI::App& app, SimulateFlags* f) {
  app.add_option("--out_dir", f->out_dir, "directory for recording.csv, labels.csv, truth.csv and circuit.json");
  app.add_option("--seed", f->seed, "random seed of the sensor noise")->check(NonNegative());
  app.add_flag("--quiet", f->quiet, "print no progress on stderr");
  app.add_option("--duration_s", f->duration_s, "length of the simulated run, s");
  app.add_option("--sample_rate_hz", f->sample_rate_hz, "sample rate of the recording, Hz");
  app.add_option("--leak_fraction", f->leak_fraction,
                 "leak flow as a fraction of the outlet flow, in [0, 0.2]; 0: a fault-free run");
  app.add_option("--leak_onset_s", f->leak_onset_s, "time the leak starts opening, s");
  app.add_option("--leak_end_s", f->leak_end_s, "time the leak has closed again, s");
  app.add_option("--noise_scale", f->noise_scale, "multiplies every sensor noise std; 0: noise-free readings");
  app.add_option("--setpoint_bar", f->setpoint_bar, "steady supply (inlet) pressure set-point, bar absolute");
  app.add_option("--outlet_area_scale", f->outlet_area_scale,
                 "scales the outlet orifice area: moves the flow / outlet-pressure operating point");
  app.add_option("--setpoint_changes", f->setpoint_changes,
                 "set-point changes as time_s:bar pairs, e.g. \"20:50,28:60\" (each ramps over 1 s)");
  app.add_option("--stop_s", f->stop_s, "time of the stop command, s");
  app.add_option("--fault", f->fault, "the run's fault: leak, blockage, sensor_drift or none (a fault-free run)");
  app.add_option("--fault_size", f->fault_size,
                 "size of the fault: leak: fraction of the outlet flow (default --leak_fraction); blockage: fraction "
                 "of the cooling channel's flow area removed (default 0.02); sensor_drift: p_out drift rate, Pa/s "
                 "(default 500)")
      ->default_str("the kind's");
  app.add_option("--fault_onset_s", f->fault_onset_s, "time the fault starts, s (default --leak_onset_s for a leak, else 37)")
      ->default_str("the kind's");
  app.add_option("--fault_end_s", f->fault_end_s, "time the fault has ended, s (default --leak_end_s for a leak, else 48.5)")
      ->default_str("the kind's");
  app.add_option("--fault_ramp_s", f->fault_ramp_s,
                 "leak and blockage: opening time, s (closing takes 0.2 s; default 1); a drift has no ramp")
      ->default_str("the kind's");
  app.add_option("--noise_burst_s", f->noise_burst_s,
                 "start of a sensor-noise burst (not a fault, labelled nuisance), s; < 0: none");
  app.add_option("--noise_burst_duration_s", f->noise_burst_duration_s, "length of the noise burst, s");
  app.add_option("--noise_burst_channel", f->noise_burst_channel,
                 "channel of the noise burst: p_in, p_out, q, t_in or t_out");
  app.add_option("--noise_burst_factor", f->noise_burst_factor, "the burst multiplies the channel's noise std by this");
  app.add_option("--cavity_volume_m3", f->cavity_volume_m3, "cavity (outlet manifold) volume, m^3: sets b = a^2/V");
  app.add_option("--heat_load_w", f->heat_load_w, "chamber heat load into the water, W");
}
constexpr double kDefaultDriftRatePaPerS = 500.0;

// The flag's value, or `fallback` when it is nan (not given).
double OrDefault(double flag_value, double fallback) {
  return std::isnan(flag_value) ? fallback : flag_value;
}

// --fault and its --fault_* flags into the options. The leak keeps the older --leak_* flags as
// its defaults, so scripts written for them still make the same runs.
absl::Status ApplyFault(const SimulateFlags& f, sim::ScenarioOptions& o) {
  const std::string& kind_name = f.fault;
  const double size = f.fault_size;
  const double onset = f.fault_onset_s;
  const double end = f.fault_end_s;
  const double ramp = f.fault_ramp_s;
  if (kind_name == "none") {
    o.leak_fraction = 0.0;
    return absl::OkStatus();
  }
  const std::optional<sim::FaultKind> kind = sim::ParseFaultKind(kind_name);
  if (!kind) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--fault: must be leak, blockage, sensor_drift or none, got '", kind_name, "'"));
  }
  if (*kind == sim::FaultKind::kLeak) {
    o.leak_fraction = OrDefault(size, o.leak_fraction);
    o.leak_onset_s = OrDefault(onset, o.leak_onset_s);
    o.leak_end_s = OrDefault(end, o.leak_end_s);
    o.leak_onset_ramp_s = OrDefault(ramp, o.leak_onset_ramp_s);
    return absl::OkStatus();
  }
  o.leak_fraction = 0.0;  // one fault per run
  if (*kind == sim::FaultKind::kBlockage) {
    sim::Blockage b;
    b.onset_s = OrDefault(onset, b.onset_s);
    b.end_s = OrDefault(end, b.end_s);
    b.onset_ramp_s = OrDefault(ramp, b.onset_ramp_s);
    b.area_fraction = OrDefault(size, kDefaultBlockageFraction);
    o.blockages.push_back(b);
  } else {
    sim::OutletSensorDrift d;
    d.onset_s = OrDefault(onset, d.onset_s);
    d.end_s = OrDefault(end, d.end_s);
    d.rate_pa_per_s = OrDefault(size, kDefaultDriftRatePaPerS);
    o.p_out_drifts.push_back(d);
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<sim::SetpointChange>> ParseSetpointChanges(absl::string_view text) {
  std::vector<sim::SetpointChange> changes;
  if (text.empty()) return changes;
  for (absl::string_view item : absl::StrSplit(text, ',')) {
    std::vector<absl::string_view> parts = absl::StrSplit(item, ':');
    double time_s = 0.0, bar = 0.0;
    if (parts.size() != 2 || !absl::SimpleAtod(parts[0], &time_s) ||
        !absl::SimpleAtod(parts[1], &bar)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--setpoint_changes: expected time_s:bar pairs separated by commas, got '", item, "'"));
    }
    changes.push_back({time_s, bar * kPaPerBar});
  }
  return changes;
}

absl::StatusOr<sim::ScenarioOptions> OptionsFromFlags(const SimulateFlags& f) {
  sim::ScenarioOptions o;
  o.duration_s = f.duration_s;
  o.sample_rate_hz = f.sample_rate_hz;
  o.seed = f.seed;
  o.leak_fraction = f.leak_fraction;
  o.leak_onset_s = f.leak_onset_s;
  o.leak_end_s = f.leak_end_s;
  o.noise_scale = f.noise_scale;
  o.setpoint_pa = f.setpoint_bar * kPaPerBar;
  o.outlet_area_scale = f.outlet_area_scale;
  o.stop_time_s = f.stop_s;
  absl::StatusOr<std::vector<sim::SetpointChange>> changes = ParseSetpointChanges(f.setpoint_changes);
  if (!changes.ok()) return changes.status();
  o.setpoint_changes = *std::move(changes);
  o.circuit.cavity_volume_m3 = f.cavity_volume_m3;
  o.heat_load_w = f.heat_load_w;
  if (absl::Status s = ApplyFault(f, o); !s.ok()) return s;
  if (f.noise_burst_s >= 0.0) {
    o.noise_bursts.push_back({f.noise_burst_channel, f.noise_burst_s, f.noise_burst_duration_s, f.noise_burst_factor});
  }
  if (absl::Status s = sim::ValidateScenario(o); !s.ok()) return s;
  return o;
}

// The reference run's three columns always (its truth.csv stays byte-identical); the blockage's
// and the drift's ground truth only when the run has them.
Recording TruthRecording(const sim::ScenarioOptions& o, const sim::SimulatedRun& run) {
  Recording truth;
  truth.channel_names = {"true_leak_kg_s", "true_c", "true_p2_pa"};
  truth.time_ns = run.recording.time_ns;
  truth.columns = {run.true_leak_kg_s, run.true_c, run.true_p2};
  if (!o.blockages.empty()) {
    truth.channel_names.push_back("true_inlet_area_scale");
    truth.columns.push_back(run.true_inlet_area_scale);
  }
  if (!o.p_out_drifts.empty()) {
    truth.channel_names.push_back("true_p_out_drift_pa");
    truth.columns.push_back(run.true_p_out_drift_pa);
  }
  return truth;
}

bool ArmedAt(const std::vector<sim::ArmingStep>& arming, double t_s) {
  bool armed = false;
  for (const sim::ArmingStep& step : arming) {
    if (step.t_s <= t_s) armed = step.armed;
  }
  return armed;
}

// circuit.json: what a run configuration needs from the circuit (every ekf.b, initial_d = b c,
// the arming) and what the run was, for a grid's manifest. b and c vary with the water
// temperature, so they are given as their means over the armed samples (and at the supply
// temperature); the operating point is the mean over armed samples outside faults and bursts.
std::string CircuitJson(const sim::ScenarioOptions& o, const sim::SimulatedRun& run) {
  const Recording& rec = run.recording;
  double b_sum = 0.0, c_sum = 0.0, p_in_sum = 0.0, p_out_sum = 0.0, q_sum = 0.0;
  int64_t armed = 0, nominal = 0;
  for (int64_t i = 0; i < rec.size(); ++i) {
    const double t = static_cast<double>(rec.time_ns[i]) * 1e-9;
    if (!ArmedAt(run.arming, t)) continue;
    ++armed;
    b_sum += run.true_b[i];
    c_sum += run.true_c[i];
    bool in_label = false;
    for (const LabelInterval& l : run.labels) {
      in_label |= l.kind != LabelKind::kCommandedTransient && rec.time_ns[i] >= l.start_ns &&
                  rec.time_ns[i] <= l.end_ns;
    }
    if (in_label) continue;
    ++nominal;
    p_in_sum += rec.columns[0][i];
    p_out_sum += run.true_p2[i];
    q_sum += rec.columns[2][i];
  }
  auto mean = [](double sum, int64_t n) { return n > 0 ? sum / static_cast<double>(n) : 0.0; };
  const double b = mean(b_sum, armed), c = mean(c_sum, armed);
  const double a_supply = sim::WaterSoundSpeed(o.circuit.supply_temperature_k);
  std::vector<std::string> arming, changes, faults, bursts;
  for (const sim::ArmingStep& s : run.arming) {
    arming.push_back(absl::StrCat("{\"t_s\": ", formats::JsonNumber(s.t_s),
                                  ", \"armed\": ", s.armed ? "true" : "false", "}"));
  }
  for (const sim::SetpointChange& c : o.setpoint_changes) {
    changes.push_back(absl::StrCat("{\"t_s\": ", formats::JsonNumber(c.time_s),
                                   ", \"setpoint_pa\": ", formats::JsonNumber(c.setpoint_pa), "}"));
  }
  auto fault = [](sim::FaultKind kind, double onset, double end, double size, const char* unit) {
    return absl::StrCat("{\"kind\": \"", std::string(sim::FaultKindName(kind)), "\", \"onset_s\": ",
                        formats::JsonNumber(onset), ", \"end_s\": ", formats::JsonNumber(end), ", \"size\": ",
                        formats::JsonNumber(size), ", \"size_unit\": \"", absl::string_view(unit), "\"}");
  };
  if (o.leak_fraction > 0.0) {
    faults.push_back(fault(sim::FaultKind::kLeak, o.leak_onset_s, o.leak_end_s, o.leak_fraction,
                           "fraction of the outlet flow"));
  }
  for (const sim::Blockage& b : o.blockages) {
    faults.push_back(fault(sim::FaultKind::kBlockage, b.onset_s, b.end_s, b.area_fraction,
                           "fraction of the channel flow area"));
  }
  for (const sim::OutletSensorDrift& d : o.p_out_drifts) {
    faults.push_back(fault(sim::FaultKind::kSensorDrift, d.onset_s, d.end_s, d.rate_pa_per_s, "Pa/s"));
  }
  for (const sim::NoiseBurst& nb : o.noise_bursts) {
    bursts.push_back(absl::StrCat("{\"channel\": \"", nb.channel, "\", \"start_s\": ",
                                  formats::JsonNumber(nb.start_s), ", \"end_s\": ",
                                  formats::JsonNumber(nb.start_s + nb.duration_s), ", \"factor\": ",
                                  formats::JsonNumber(nb.factor), "}"));
  }
  std::string json = "{\n";
  absl::StrAppend(&json, "  \"b\": ", formats::JsonNumber(b), ",\n");
  absl::StrAppend(&json, "  \"b_at_supply_temperature\": ",
                  formats::JsonNumber(a_supply * a_supply / o.circuit.cavity_volume_m3), ",\n");
  absl::StrAppend(&json, "  \"c\": ", formats::JsonNumber(c), ",\n");
  absl::StrAppend(&json, "  \"d\": ", formats::JsonNumber(b * c), ",\n");
  absl::StrAppend(&json, "  \"cavity_volume_m3\": ", formats::JsonNumber(o.circuit.cavity_volume_m3), ",\n");
  absl::StrAppend(&json, "  \"setpoint_pa\": ", formats::JsonNumber(o.setpoint_pa), ",\n");
  absl::StrAppend(&json, "  \"outlet_area_scale\": ", formats::JsonNumber(o.outlet_area_scale), ",\n");
  absl::StrAppend(&json, "  \"noise_scale\": ", formats::JsonNumber(o.noise_scale), ",\n");
  absl::StrAppend(&json, "  \"heat_load_w\": ", formats::JsonNumber(o.heat_load_w), ",\n");
  absl::StrAppend(&json, "  \"operating_point\": {\"p_in_pa\": ", formats::JsonNumber(mean(p_in_sum, nominal)),
                  ", \"p_out_pa\": ", formats::JsonNumber(mean(p_out_sum, nominal)),
                  ", \"q_kg_s\": ", formats::JsonNumber(mean(q_sum, nominal)), "},\n");
  absl::StrAppend(&json, "  \"sample_rate_hz\": ", formats::JsonNumber(o.sample_rate_hz), ",\n");
  absl::StrAppend(&json, "  \"duration_s\": ", formats::JsonNumber(o.duration_s), ",\n");
  absl::StrAppend(&json, "  \"seed\": ", o.seed, ",\n");
  absl::StrAppend(&json, "  \"setpoint_changes\": [", absl::StrJoin(changes, ", "), "],\n");
  absl::StrAppend(&json, "  \"faults\": [", absl::StrJoin(faults, ", "), "],\n");
  absl::StrAppend(&json, "  \"noise_bursts\": [", absl::StrJoin(bursts, ", "), "],\n");
  absl::StrAppend(&json, "  \"arming\": [", absl::StrJoin(arming, ", "), "]\n}\n");
  return json;
}

absl::Status WriteText(const std::string& path, const std::string& text) {
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) return absl::UnavailableError(absl::StrCat("cannot write ", path));
  const bool ok = std::fwrite(text.data(), 1, text.size(), file) == text.size();
  if (std::fclose(file) != 0 || !ok) return absl::UnavailableError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

}  // namespace

int SimulateCommand(const std::vector<std::string>& args) {
  std::unique_ptr<CLI::App> app = NewCommandApp(
      "hotfire simulate",
      "Simulates a run of the water-cooling circuit: recording.csv, labels.csv, truth.csv and circuit.json in "
      "--out_dir. With only --out_dir it is the reference run (tests/data/reference_run/).");
  SimulateFlags flags;
  AddFlags(*app, &flags);
  if (std::optional<int> done = ParseCommandLine(*app, args)) return *done;
  if (std::optional<int> missing = RequireFlags(*app, {"--out_dir"})) return *missing;
  const std::string& out_dir = flags.out_dir;
  absl::StatusOr<sim::ScenarioOptions> options = OptionsFromFlags(flags);
  if (!options.ok()) return UsageError(*app, options.status().message());
  if (absl::Status created = CreateOutputDirectory(out_dir); !created.ok()) {
    std::fprintf(stderr, "hotfire simulate: %s\n", std::string(created.message()).c_str());
    return 1;
  }

  // Progress lines on a terminal only (a log file gets the result line, not ten lines of percent).
  const bool quiet = flags.quiet || ::isatty(STDERR_FILENO) != 1;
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
  const std::string circuit_path = (std::filesystem::path(out_dir) / "circuit.json").string();
  for (absl::Status s : {formats::WriteRecordingCsv(run->recording, recording_path),
                         formats::WriteLabelsCsv(run->labels, labels_path),
                         formats::WriteRecordingCsv(TruthRecording(*options, *run), truth_path),
                         WriteText(circuit_path, CircuitJson(*options, *run))}) {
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
  for (const sim::Blockage& b : options->blockages) {
    leak = absl::StrCat("blockage ", b.area_fraction * 100.0, "% of the channel area from ",
                        b.onset_s, " s to ", b.end_s, " s");
  }
  for (const sim::OutletSensorDrift& d : options->p_out_drifts) {
    leak = absl::StrCat("p_out drift ", d.rate_pa_per_s, " Pa/s from ", d.onset_s, " s to ",
                        d.end_s, " s");
  }
  std::printf("simulated %lld samples (%g s at %g Hz, seed %llu, %s, %zu labels) into %s\n",
              static_cast<long long>(run->recording.size()), options->duration_s,
              options->sample_rate_hz, static_cast<unsigned long long>(options->seed),
              leak.c_str(), run->labels.size(), out_dir.c_str());
  return 0;
}

}  // namespace hotfire::cli
