#!/usr/bin/python3
"""The generality grid: simulated runs of several water-cooling circuits, and their scores.

Hotfire's detection must be shown to work on circuits other than the one `hotfire simulate`'s
defaults describe. This script makes those circuits' runs and scores a detector on them.

Usage (from the repository root, after building `hotfire`; Debian's /usr/bin/python3 has numpy):

    /usr/bin/python3 scripts/generality_grid.py generate [--out out/generality] [--jobs 2]
    /usr/bin/python3 scripts/generality_grid.py score --config configs/reference_run.json \
        --detector ekf_p_out [--json out/generality/score_ekf_p_out.json]
    /usr/bin/python3 scripts/generality_grid.py score --peer pca
    /usr/bin/python3 scripts/generality_grid.py summary out/generality/score_*.json

`generate` writes out/generality/<circuit>/<run>/ (recording.csv, labels.csv, truth.csv,
circuit.json, by `hotfire simulate`) and out/generality/manifest.json, which lists every run with
its circuit, fault kind, size, seed, set-point-change flag, role and the circuit's b and arming.
The grid (CIRCUITS x FAULTS x sizes x SCORE_SEEDS, each steady and with a commanded set-point
change of 8-20 % of the feed before the fault; per circuit also fault-free runs and noise-burst
runs) is fixed below. Runs with role "tune" are fault-free and use TUNE_SEEDS, disjoint from the
SCORE_SEEDS of every scored run: tune on them, never on what is scored.

`score` scores every run of role "score": for a configuration, it fills the circuit's b into every
`ekf.b` and the circuit's arming into `arming`, runs `hotfire detect` and `hotfire evaluate
--format=json`; for `--peer pca`, a textbook PCA monitor (Hotelling T^2 and Q on 20 ms means
of p_in, p_out and q, limits at the 99.9th percentile of the circuit's first tune run) whose
episodes are scored by the same `hotfire evaluate`. It prints Markdown tables and writes JSON.
"""

import argparse
import concurrent.futures
import copy
import json
import os
import subprocess
import sys

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUT = os.path.join(REPO, "out", "generality")
DEFAULT_HOTFIRE = os.path.join(REPO, "build", "clients", "cli", "hotfire")

# --- The grid -------------------------------------------------------------------------------------

# Circuits: cavity volume (b = a^2/V), operating point (feed set-point, outlet orifice area scale)
# and sensor noise (a factor on every sensor's noise std). "reference" is simulate's defaults.
CIRCUITS = {
    "reference": {"cavity_volume_m3": 1.0e-3, "setpoint_bar": 60.0, "outlet_area_scale": 1.0,
                  "noise_scale": 1.0},
    "small_cavity_high_p": {"cavity_volume_m3": 0.4e-3, "setpoint_bar": 75.0,
                            "outlet_area_scale": 0.9, "noise_scale": 0.7},
    "large_cavity_low_p": {"cavity_volume_m3": 3.0e-3, "setpoint_bar": 40.0,
                           "outlet_area_scale": 1.2, "noise_scale": 1.5},
    "manifold_noisy": {"cavity_volume_m3": 6.0e-3, "setpoint_bar": 55.0, "outlet_area_scale": 0.8,
                       "noise_scale": 2.0},
    "low_flow_quiet": {"cavity_volume_m3": 2.0e-3, "setpoint_bar": 30.0, "outlet_area_scale": 1.4,
                       "noise_scale": 0.5},
}
# Fault kinds and sizes: the smallest as small as the reference run's 0.5 % leak (a 0.5 % loss of
# channel area moves c by 0.5 %, as a 0.5 % leak moves Eq. 5's c estimate by 0.44 %); a 500 Pa/s
# drift reaches that leak's P2 shift (7.4 kPa at 50 bar) in 15 s.
FAULTS = {
    "leak": (0.005, 0.02),          # fraction of the outlet flow
    "blockage": (0.005, 0.02),      # fraction of the cooling channel's flow area
    "sensor_drift": (500.0, 2000.0),  # p_out drift, Pa/s
}
SCORE_SEEDS = tuple(range(1, 11))
TUNE_SEEDS = (1001, 1002, 1003)  # fault-free; disjoint from SCORE_SEEDS
# One longer fault-free run per circuit, what `score --tune_target` tunes on: a false-alarm target
# of about 1 per hour cannot be checked on 90 s of armed data (tune refuses, rightly).
TUNE_LONG_SEED = 1004
TUNE_LONG_DURATION_S = 600.0
BURST_CHANNELS = ("p_out", "q", "p_in")  # rotated over the seeds
BURST_FACTOR = 5.0

# Timeline of every run (s): start-up 1-3.5 (armed from 5.5), optional set-point change at 12
# (disarmed to 15), fault 20-27 (7 s) or a 1 s noise burst at 20, stop at 36, end at 40.
DURATION_S = 40.0
STOP_S = 36.0
CHANGE_S = 12.0
FAULT_ONSET_S = 20.0
FAULT_END_S = 27.0
BURST_S = 20.0
BURST_DURATION_S = 1.0


def setpoint_change_bar(circuit, seed):
    """The commanded set-point change of a run: 8-20 % of the feed, down for odd seeds, up for even."""
    fraction = 0.08 + 0.02 * (seed % 7)  # 8, 10, ..., 20 %
    sign = -1.0 if seed % 2 else 1.0
    return round(CIRCUITS[circuit]["setpoint_bar"] * (1.0 + sign * fraction), 3)


def size_label(kind, size):
    """A run-name-safe label of a fault size: 0.5pct, 2pct, 500paps."""
    if kind == "sensor_drift":
        return "%gpaps" % size
    return "%gpct" % (size * 100.0)


def grid_runs(score_seeds=SCORE_SEEDS):
    """Every run of the grid, as manifest entries without b and arming (which simulate computes)."""
    runs = []
    for circuit in CIRCUITS:
        def add(name, role, seed, kind="none", size=0.0, change=False, burst=None):
            runs.append({"circuit": circuit, "run": name, "role": role, "seed": seed,
                         "kind": kind, "size": size, "setpoint_change": change,
                         "setpoint_change_bar": setpoint_change_bar(circuit, seed) if change else None,
                         "noise_burst_channel": burst})
        for seed in TUNE_SEEDS:
            add("tune_steady_s%d" % seed, "tune", seed)
        add("tune_change_s%d" % TUNE_SEEDS[-1], "tune", TUNE_SEEDS[-1], change=True)
        add("tune_long_s%d" % TUNE_LONG_SEED, "tune", TUNE_LONG_SEED)
        runs[-1]["duration_s"] = TUNE_LONG_DURATION_S
        for seed in score_seeds:
            for change in (False, True):
                mode = "change" if change else "steady"
                add("fault_free_%s_s%02d" % (mode, seed), "score", seed, change=change)
                for kind, sizes in FAULTS.items():
                    for size in sizes:
                        add("%s_%s_%s_s%02d" % (kind, size_label(kind, size), mode, seed), "score",
                            seed, kind, size, change)
            channel = BURST_CHANNELS[seed % len(BURST_CHANNELS)]
            add("noise_burst_%s_s%02d" % (channel, seed), "score", seed, kind="noise_burst",
                burst=channel)
    return runs


def simulate_args(run):
    """The `hotfire simulate` flags of one run."""
    c = CIRCUITS[run["circuit"]]
    duration = run.get("duration_s", DURATION_S)
    args = ["simulate", "--quiet", "--seed=%d" % run["seed"],
            "--duration_s=%g" % duration, "--stop_s=%g" % (duration - (DURATION_S - STOP_S)),
            "--cavity_volume_m3=%g" % c["cavity_volume_m3"],
            "--setpoint_bar=%g" % c["setpoint_bar"],
            "--outlet_area_scale=%g" % c["outlet_area_scale"],
            "--noise_scale=%g" % c["noise_scale"]]
    if run["setpoint_change"]:
        args.append("--setpoint_changes=%g:%g" % (CHANGE_S, run["setpoint_change_bar"]))
    if run["kind"] in FAULTS:
        args += ["--fault=" + run["kind"], "--fault_size=%g" % run["size"],
                 "--fault_onset_s=%g" % FAULT_ONSET_S, "--fault_end_s=%g" % FAULT_END_S]
    else:
        args.append("--fault=none")
    if run["noise_burst_channel"]:
        args += ["--noise_burst_s=%g" % BURST_S,
                 "--noise_burst_duration_s=%g" % BURST_DURATION_S,
                 "--noise_burst_channel=" + run["noise_burst_channel"],
                 "--noise_burst_factor=%g" % BURST_FACTOR]
    return args


def run_dir(out, run):
    return os.path.join(out, run["circuit"], run["run"])


def check_call(cmd, what):
    """Runs cmd; on failure raises with its stderr (so a parallel worker's error is readable)."""
    result = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if result.returncode != 0:
        raise RuntimeError("%s failed (%d): %s\n%s" % (what, result.returncode, " ".join(cmd),
                                                       result.stderr.strip()))
    return result.stdout


def generate_run(hotfire, out, run):
    """Simulates one run (unless its circuit.json is already there) and returns its manifest entry."""
    directory = run_dir(out, run)
    circuit_json = os.path.join(directory, "circuit.json")
    if not os.path.exists(circuit_json):
        check_call([hotfire] + simulate_args(run) + ["--out_dir=" + directory], "simulate")
    with open(circuit_json) as f:
        circuit = json.load(f)
    entry = dict(run)
    entry.update({"dir": os.path.relpath(directory, out), "b": circuit["b"],
                  "arming": circuit["arming"], "faults": circuit["faults"],
                  "noise_bursts": circuit["noise_bursts"],
                  "operating_point": circuit["operating_point"]})
    return entry


def parallel_map(function, items, jobs):
    """function over items with `jobs` worker threads (each mostly waits on a subprocess), in order."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(function, items))


def parse_seeds(text):
    """"1-10" or "11,12,15" -> a tuple of seeds; disjoint from the tune seeds."""
    seeds = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds += list(range(int(lo), int(hi or lo) + 1))
    if set(seeds) & set(TUNE_SEEDS + (TUNE_LONG_SEED,)):
        sys.exit("generate: score seeds must be disjoint from the tune seeds %s" % (TUNE_SEEDS + (TUNE_LONG_SEED,),))
    return tuple(seeds)


def generate(args):
    score_seeds = parse_seeds(args.score_seeds)
    runs = grid_runs(score_seeds)
    if args.circuits:
        runs = [r for r in runs if r["circuit"] in args.circuits.split(",")]
    print("generating %d runs into %s with %d processes" % (len(runs), args.out, args.jobs),
          file=sys.stderr)
    entries = parallel_map(lambda r: generate_run(args.hotfire, args.out, r), runs, args.jobs)
    manifest = {
        "about": "Hotfire generality grid, made by scripts/generality_grid.py generate",
        "seeds": {"score": list(score_seeds), "tune": list(TUNE_SEEDS) + [TUNE_LONG_SEED],
                  "note": "runs with role tune are fault-free and use seeds disjoint from every "
                          "scored run's: tune on them only, never on runs with role score"},
        "timeline_s": {"duration": DURATION_S, "stop": STOP_S, "setpoint_change": CHANGE_S,
                       "fault_onset": FAULT_ONSET_S, "fault_end": FAULT_END_S,
                       "noise_burst": BURST_S, "noise_burst_duration": BURST_DURATION_S},
        "circuits": CIRCUITS,
        "fault_sizes": {k: list(v) for k, v in FAULTS.items()},
        "runs": entries,
    }
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=1)
    print("wrote %s (%d runs)" % (os.path.join(args.out, "manifest.json"), len(entries)),
          file=sys.stderr)


# --- Scoring --------------------------------------------------------------------------------------

def fill_config(base, b, arming):
    """A copy of the run configuration `base` with every ekf.b set to b and arming replaced."""
    config = copy.deepcopy(base)

    def visit(node):
        if isinstance(node, dict):
            if isinstance(node.get("ekf"), dict):
                node["ekf"]["b"] = b
            for value in node.values():
                visit(value)
        elif isinstance(node, list):
            for value in node:
                visit(value)
    visit(config.get("detectors", []))
    config["arming"] = [{"t_s": a["t_s"], "armed": a["armed"]} for a in arming]
    return config


def read_csv_rows(path):
    with open(path) as f:
        lines = [line.rstrip("\r\n") for line in f if line.strip()]
    header = lines[0].split(",")
    return [dict(zip(header, line.split(","))) for line in lines[1:]]


def write_scoring_labels(directory, path):
    """labels.csv without the nuisance rows: alarms in a noise burst are counted here, apart, and an
    evaluate that does not know the nuisance kind can still read the rest."""
    with open(os.path.join(directory, "labels.csv")) as f:
        lines = f.readlines()
    with open(path, "w") as f:
        f.writelines([lines[0]] + [l for l in lines[1:] if ",nuisance," not in l])


def read_episodes(path, detector):
    """[(start_s, end_s)] of one detector's episodes in an episodes.csv."""
    return [(int(r["start_ns"]) * 1e-9, int(r["end_ns"]) * 1e-9) for r in read_csv_rows(path)
            if r["detector"] == detector]


def armed_seconds(arming, duration_s):
    """Total armed time of an arming schedule over [0, duration_s]."""
    total, armed_since = 0.0, None
    for step in arming:
        if step["armed"] and armed_since is None:
            armed_since = step["t_s"]
        elif not step["armed"] and armed_since is not None:
            total += step["t_s"] - armed_since
            armed_since = None
    if armed_since is not None:
        total += duration_s - armed_since
    return total


def evaluate(hotfire, directory, episodes_path, detector):
    """`hotfire evaluate --format=json` of one detector on one run: its JSON entry."""
    labels = os.path.join(os.path.dirname(episodes_path), "labels_scored.csv")
    write_scoring_labels(directory, labels)
    out = check_call([hotfire, "evaluate", "--recording=" + os.path.join(directory, "recording.csv"),
                      "--labels=" + labels, "--episodes=" + episodes_path,
                      "--detector=" + detector, "--format=json"], "evaluate")
    return json.loads(out)["detectors"][0]


def tune_circuits(hotfire, out, base, tag, entries, circuits, target, extra_args=()):
    """`hotfire tune` of `base` per circuit, on that circuit's long fault-free tune run only (a seed
    disjoint from every scored run): {circuit: tuned configuration}. Its arming schedule and b are
    filled in before tuning; each scored run then gets its own b and arming."""
    tuned = {}
    for circuit in circuits:
        runs = [e for e in entries if e["role"] == "tune" and e["circuit"] == circuit
                and e["run"].startswith("tune_long")]
        if not runs:
            sys.exit("score: circuit %s has no steady tune run to tune on" % circuit)
        work = os.path.join(out, circuit, "tuned", tag)
        os.makedirs(work, exist_ok=True)
        filled = os.path.join(work, "base.json")
        with open(filled, "w") as f:
            json.dump(fill_config(base, runs[0]["b"], runs[0]["arming"]), f, indent=1)
        tuned_path = os.path.join(work, "tuned.json")
        cmd = [hotfire, "tune", "--config", filled, "--target_false_alarms_per_hour", str(target),
               "--out", tuned_path, "--report", os.path.join(work, "report.md")] + list(extra_args)
        for e in runs:
            cmd += ["--recording", os.path.join(out, e["dir"], "recording.csv")]
        check_call(cmd, "tune")
        with open(tuned_path) as f:
            tuned[circuit] = json.load(f)
        print("tuned %s on %s: %s" % (circuit, ", ".join(e["run"] for e in runs), tuned_path), file=sys.stderr)
    return tuned


def score_run_with_config(hotfire, out, base, tag, detector, entry):
    """Runs detect with the circuit-filled configuration, then evaluate; returns the run's result."""
    directory = os.path.join(out, entry["dir"])
    work = os.path.join(directory, "score", tag)
    os.makedirs(work, exist_ok=True)
    config_path = os.path.join(work, "config.json")
    with open(config_path, "w") as f:
        json.dump(fill_config(base, entry["b"], entry["arming"]), f, indent=1)
    check_call([hotfire, "detect", "--quiet", "--recording=" + os.path.join(directory, "recording.csv"),
                "--config=" + config_path, "--out_dir=" + work, "--outputs=none"], "detect")
    return run_result(hotfire, entry, directory, os.path.join(work, "episodes.csv"), detector)


def run_result(hotfire, entry, directory, episodes_path, detector):
    """The numbers the tables need from one scored run."""
    scored = evaluate(hotfire, directory, episodes_path, detector)
    episodes = read_episodes(episodes_path, detector)
    bursts = entry.get("noise_bursts") or []
    burst_alarms = sum(1 for (start, end) in episodes for nb in bursts
                       if start <= nb["end_s"] and end >= nb["start_s"])
    faults = scored["faults"]
    return {
        "circuit": entry["circuit"], "run": entry["run"], "kind": entry["kind"],
        "size": entry["size"], "setpoint_change": entry["setpoint_change"],
        "detected": [f["detected"] for f in faults],
        "detected_by_open_episode": [f["detected_by_open_episode"] for f in faults],
        "delay_s": [f["delay_s"] for f in faults],
        "f1": scored["pointwise"]["f1"],
        "pointwise": scored["pointwise"],
        "false_alarms": scored["false_alarms"],
        "transient_alarms": scored["transient_alarms"],
        "armed_s": armed_seconds(entry["arming"], DURATION_S),
        "burst_alarms": burst_alarms,
    }


# --- The PCA peer ---------------------------------------------------------------------------------

PCA_CHANNELS = ("p_in", "p_out", "q")
PCA_BLOCK = 20  # samples: 20 ms means at 1 kHz
PCA_QUANTILE = 99.9
PCA_VARIANCE = 0.90  # components kept: the fewest explaining this much of the variance
PCA_PERSISTENCE = 1  # consecutive blocks over a limit before an alarm; 1: the textbook rule


def read_channels(path, names):
    """(time_ns int64 array, [column arrays]) of the named channels of a recording CSV."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return data[:, 0].astype(np.int64), [data[:, header.index(n)] for n in names]


def block_means(time_ns, columns, block=PCA_BLOCK):
    """Means over consecutive blocks of `block` samples: (block start ns, block end ns, X)."""
    n = (len(time_ns) // block) * block
    x = np.stack([c[:n].reshape(-1, block).mean(axis=1) for c in columns], axis=1)
    return time_ns[:n:block], time_ns[block - 1:n:block], x


def armed_mask(start_ns, end_ns, arming):
    """True for blocks lying wholly inside armed time."""
    mask = np.zeros(len(start_ns), dtype=bool)
    steps = list(arming) + [{"t_s": float("inf"), "armed": False}]
    for step, following in zip(steps, steps[1:]):
        if step["armed"]:
            lo, hi = step["t_s"] * 1e9, following["t_s"] * 1e9
            mask |= (start_ns >= lo) & (end_ns < hi)
    return mask


class PcaMonitor:
    """Textbook PCA monitoring (e.g. MacGregor & Kourti 1995): standardise with the training mean
    and std; keep the k leading eigenvectors P of the correlation matrix (eigenvalues l); for a
    standardised sample x, t = P'x, T^2 = sum t_i^2 / l_i, Q = |x - P t|^2. An alarm when T^2 or Q
    exceeds its limit, the 99.9th percentile of the training values."""

    def __init__(self, x_train):
        self.mean = x_train.mean(axis=0)
        self.std = x_train.std(axis=0, ddof=1)
        z = (x_train - self.mean) / self.std
        eigenvalues, eigenvectors = np.linalg.eigh(np.cov(z, rowvar=False))
        order = np.argsort(eigenvalues)[::-1]
        eigenvalues, eigenvectors = eigenvalues[order], eigenvectors[:, order]
        explained = np.cumsum(eigenvalues) / eigenvalues.sum()
        self.k = min(int(np.searchsorted(explained, PCA_VARIANCE) + 1), z.shape[1] - 1)
        self.p = eigenvectors[:, :self.k]
        self.eigenvalues = eigenvalues[:self.k]
        t2, q = self.statistics(x_train)
        self.t2_limit = np.percentile(t2, PCA_QUANTILE)
        self.q_limit = np.percentile(q, PCA_QUANTILE)

    def statistics(self, x):
        z = (x - self.mean) / self.std
        t = z @ self.p
        residual = z - t @ self.p.T
        return (t ** 2 / self.eigenvalues).sum(axis=1), (residual ** 2).sum(axis=1)

    def flags(self, x):
        t2, q = self.statistics(x)
        return (t2 > self.t2_limit) | (q > self.q_limit)


def persistent(flags, blocks):
    """flags kept only where they are part of a run of at least `blocks` consecutive flags; the
    alarm starts at the run's `blocks`-th block (when the rule could first know)."""
    if blocks <= 1:
        return flags
    kept = np.zeros_like(flags)
    run = 0
    for i, flagged in enumerate(flags):
        run = run + 1 if flagged else 0
        if run >= blocks:
            kept[i] = True
    return kept


def flagged_episodes(start_ns, end_ns, flags):
    """[(start_ns, end_ns)] of the runs of consecutive flagged blocks."""
    episodes, open_start = [], None
    for i, flagged in enumerate(flags):
        if flagged and open_start is None:
            open_start = start_ns[i]
        if open_start is not None and (not flagged or i == len(flags) - 1):
            episodes.append((int(open_start), int(end_ns[i if flagged else i - 1])))
            open_start = None
    return episodes


def train_pca(out, entries, circuit):
    """The circuit's PCA monitor, trained on the armed blocks of its first steady tune run."""
    tune = next(e for e in entries if e["circuit"] == circuit and e["role"] == "tune"
                and not e["setpoint_change"])
    time_ns, columns = read_channels(os.path.join(out, tune["dir"], "recording.csv"), PCA_CHANNELS)
    start, end, x = block_means(time_ns, columns)
    return PcaMonitor(x[armed_mask(start, end, tune["arming"])]), tune["run"]


def score_run_with_pca(hotfire, out, monitors, entry, persistence=PCA_PERSISTENCE):
    """Flags one run with its circuit's monitor, writes the episodes and scores them."""
    directory = os.path.join(out, entry["dir"])
    work = os.path.join(directory, "score", "pca")
    os.makedirs(work, exist_ok=True)
    time_ns, columns = read_channels(os.path.join(directory, "recording.csv"), PCA_CHANNELS)
    start, end, x = block_means(time_ns, columns)
    flags = persistent(monitors[entry["circuit"]].flags(x) & armed_mask(start, end, entry["arming"]),
                       persistence)
    episodes_path = os.path.join(work, "episodes.csv")
    with open(episodes_path, "w") as f:
        f.write("detector,direction,flag,start_ns,end_ns\n")
        for lo, hi in flagged_episodes(start, end, flags):
            f.write("pca,s1,t2_or_q_above_limit,%d,%d\n" % (lo, hi))
    return run_result(hotfire, entry, directory, episodes_path, "pca")


# --- Tables ---------------------------------------------------------------------------------------

def mean_or_none(values):
    return sum(values) / len(values) if values else None


def summarise(results):
    """Aggregates of a group of scored faulted runs (one fault each). A fault evaluate counts as
    detected by an episode already open at its onset (a detector stuck on since a set-point change,
    a redline of another circuit) is counted apart: the delays and the 0.5 s / 1 s counts are over
    the faults found by an episode starting at or after the onset only."""
    detected = [r for r in results if r["detected"] and r["detected"][0]]
    after_onset = [r for r in detected if not r["detected_by_open_episode"][0]]
    delays = [r["delay_s"][0] for r in after_onset]
    f1 = [r["f1"] for r in results if r["f1"] is not None]
    return {"runs": len(results), "found": len(detected),
            "found_by_open_episode": len(detected) - len(after_onset),
            "found_after_onset": len(after_onset),
            "within_0_5_s": sum(1 for d in delays if d <= 0.5),
            "within_1_s": sum(1 for d in delays if d <= 1.0),
            "mean_delay_s": mean_or_none(delays), "mean_f1": mean_or_none(f1)}


def fault_table(results):
    """Rows per circuit x fault kind x size x (steady | set-point change)."""
    rows = []
    for circuit in CIRCUITS:
        for kind, sizes in FAULTS.items():
            for size in sizes:
                for change in (False, True):
                    group = [r for r in results if r["circuit"] == circuit and r["kind"] == kind
                             and r["size"] == size and r["setpoint_change"] == change]
                    if group:
                        row = {"circuit": circuit, "kind": kind, "size": size,
                               "setpoint_change": change}
                        row.update(summarise(group))
                        rows.append(row)
    return rows


def false_alarm_table(results):
    """Per circuit: false alarms per armed hour on fault-free runs, and alarms in noise bursts."""
    rows = []
    for circuit in [c for c in CIRCUITS if any(r["circuit"] == c for r in results)]:
        row = {"circuit": circuit}
        for change in (False, True):
            group = [r for r in results if r["circuit"] == circuit and r["kind"] == "none"
                     and r["setpoint_change"] == change]
            alarms = sum(r["false_alarms"] for r in group)
            hours = sum(r["armed_s"] for r in group) / 3600.0
            key = "change" if change else "steady"
            row[key + "_runs"] = len(group)
            row[key + "_false_alarms"] = alarms
            row[key + "_false_alarms_per_hour"] = alarms / hours if hours > 0 else None
        bursts = [r for r in results if r["circuit"] == circuit and r["kind"] == "noise_burst"]
        row["burst_runs"] = len(bursts)
        row["burst_alarms"] = sum(r["burst_alarms"] for r in bursts)
        row["burst_runs_alarmed"] = sum(1 for r in bursts if r["burst_alarms"] > 0)
        rows.append(row)
    return rows


def fmt(value, spec="%.2f"):
    return "-" if value is None else spec % value


def size_text(kind, size):
    return "%g Pa/s" % size if kind == "sensor_drift" else "%g %%" % (size * 100.0)


def markdown(title, fault_rows, alarm_rows, overall):
    lines = ["## " + title, "",
             "| circuit | fault | size | set-point change | found | of which by an episode open at the onset | found after onset: <= 0.5 s | <= 1 s | mean delay (s) | F1 |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in fault_rows:
        lines.append("| %s | %s | %s | %s | %d/%d | %d | %d | %d | %s | %s |" % (
            r["circuit"], r["kind"], size_text(r["kind"], r["size"]),
            "yes" if r["setpoint_change"] else "no", r["found"], r["runs"],
            r["found_by_open_episode"], r["within_0_5_s"],
            r["within_1_s"], fmt(r["mean_delay_s"]), fmt(r["mean_f1"])))
    lines += ["", "| circuit | false alarms / armed h (steady) | false alarms / armed h (set-point change) | noise bursts alarmed | alarms in bursts |",
              "| --- | --- | --- | --- | --- |"]
    for r in alarm_rows:
        lines.append("| %s | %s (%d in %d runs) | %s (%d in %d runs) | %d/%d | %d |" % (
            r["circuit"], fmt(r["steady_false_alarms_per_hour"], "%.0f"), r["steady_false_alarms"],
            r["steady_runs"], fmt(r["change_false_alarms_per_hour"], "%.0f"),
            r["change_false_alarms"], r["change_runs"], r["burst_runs_alarmed"], r["burst_runs"],
            r["burst_alarms"]))
    lines += ["", "Overall: %(found)d of %(runs)d faults found (%(found_by_open_episode)d by an "
              "episode already open at the onset, %(found_after_onset)d after it), "
              "%(within_1_s)d within 1 s, "
              "%(within_0_5_s)d within 0.5 s; mean delay %(delay)s s; mean point-wise F1 %(f1)s." % dict(
                  overall, delay=fmt(overall["mean_delay_s"]), f1=fmt(overall["mean_f1"])), ""]
    return "\n".join(lines)


def load_manifest(out):
    with open(os.path.join(out, "manifest.json")) as f:
        return json.load(f)["runs"]


def score(args):
    entries = load_manifest(args.out)
    scored = [e for e in entries if e["role"] == "score"]
    if args.circuits:
        scored = [e for e in scored if e["circuit"] in args.circuits.split(",")]
    if args.peer == "pca":
        circuits = sorted({e["circuit"] for e in scored})
        trained = {c: train_pca(args.out, entries, c) for c in circuits}
        monitors = {c: m for c, (m, _) in trained.items()}
        title = "PCA T^2/Q peer (limits from each circuit's tune run %s)" % ", ".join(
            sorted({run for _, run in trained.values()}))
        tag = "pca" if args.pca_persistence == 1 else "pca_persist%d" % args.pca_persistence
        if args.pca_persistence > 1:
            title += ", alarm after %d consecutive 20 ms blocks over a limit" % args.pca_persistence
        results = parallel_map(
            lambda e: score_run_with_pca(args.hotfire, args.out, monitors, e, args.pca_persistence),
            scored, args.jobs)
    else:
        if not args.config or not args.detector:
            sys.exit("score: give --config and --detector, or --peer pca")
        with open(args.config) as f:
            base = json.load(f)
        tag = "%s.%s" % (os.path.splitext(os.path.basename(args.config))[0], args.detector)
        title = "%s, detector %s" % (os.path.relpath(args.config, REPO), args.detector)
        if args.tune_target:
            tag += ".tuned%g" % args.tune_target
            title += ", tuned per circuit by `hotfire tune` on its fault-free tune runs for %g false alarms/h" % (
                args.tune_target)
            circuits = sorted({e["circuit"] for e in scored})
            tuned = tune_circuits(args.hotfire, args.out, base, tag, entries, circuits, args.tune_target,
                                  args.tune_args.split())
            results = parallel_map(
                lambda e: score_run_with_config(args.hotfire, args.out, tuned[e["circuit"]], tag, args.detector, e),
                scored, args.jobs)
        else:
            results = parallel_map(
                lambda e: score_run_with_config(args.hotfire, args.out, base, tag, args.detector, e),
                scored, args.jobs)
    faulted = [r for r in results if r["kind"] in FAULTS]
    report = {"title": title, "faults": fault_table(results),
              "false_alarms": false_alarm_table(results), "overall": summarise(faulted),
              "runs": results}
    print(markdown(title, report["faults"], report["false_alarms"], report["overall"]))
    json_path = args.json or os.path.join(args.out, "score_%s.json" % tag)
    with open(json_path, "w") as f:
        json.dump(report, f, indent=1)
    print("wrote %s" % json_path, file=sys.stderr)


def pooled_row(path):
    """One detector's pooled figures from a score JSON: faults (from `overall`), false alarms
    summed over the fault-free runs and divided by their summed armed time, noise bursts alarmed,
    and the faults found and F1 by fault kind."""
    with open(path) as f:
        report = json.load(f)
    runs = report["runs"]
    fault_free = [r for r in runs if r["kind"] == "none"]
    bursts = [r for r in runs if r["kind"] == "noise_burst"]
    armed_h = sum(r["armed_s"] for r in fault_free) / 3600.0
    false_alarms = sum(r["false_alarms"] for r in fault_free)
    kinds = {kind: summarise([r for r in runs if r["kind"] == kind]) for kind in FAULTS}
    return {"title": report["title"], "overall": report["overall"], "false_alarms": false_alarms,
            "armed_h": armed_h, "bursts": len(bursts),
            "bursts_alarmed": sum(1 for r in bursts if r["burst_alarms"]), "kinds": kinds}


def summary(args):
    """The pooled table of docs/generality.md from score JSONs, one row per JSON."""
    rows = [pooled_row(path) for path in args.json]
    lines = ["| detector | faults found | of them by an episode open at onset | found <= 0.5 s | <= 1 s | "
             "mean delay s | point-wise F1 | false alarms | per armed hour | noise bursts alarmed |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        o = r["overall"]
        rate = r["false_alarms"] / r["armed_h"] if r["armed_h"] > 0 else float("nan")
        lines.append("| %s | %d of %d | %d | %d | %d | %s | %s | %d | %.0f | %d of %d |" % (
            r["title"], o["found"], o["runs"], o["found_by_open_episode"], o["within_0_5_s"], o["within_1_s"],
            fmt(o["mean_delay_s"]), fmt(o["mean_f1"]), r["false_alarms"], rate, r["bursts_alarmed"], r["bursts"]))
    lines += ["", "By fault kind (found / found <= 0.5 s / <= 1 s / point-wise F1, of the runs of that kind):", ""]
    for r in rows:
        parts = ["%s %d/%d, %d, %d, F1 %s" % (kind, k["found"], k["runs"], k["within_0_5_s"], k["within_1_s"],
                                             fmt(k["mean_f1"])) for kind, k in r["kinds"].items()]
        lines.append("- %s: %s; armed time of the fault-free runs %.2f h" % (r["title"], "; ".join(parts),
                                                                            r["armed_h"]))
    print("\n".join(lines))


def main(argv=None):
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--out", default=DEFAULT_OUT, help="grid directory (default out/generality)")
    common.add_argument("--hotfire", default=DEFAULT_HOTFIRE, help="the hotfire CLI")
    common.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    common.add_argument("--circuits", default="", help="comma-separated subset of the circuits")
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    generator = commands.add_parser("generate", parents=[common],
                                    help="simulate the grid's runs and write manifest.json")
    generator.add_argument("--score_seeds", default="1-10",
                           help="seeds of the scored runs, e.g. 1-10 (development) or 11-20 (held out)")
    scorer = commands.add_parser("score", parents=[common],
                                 help="score a detector (or the PCA peer) on the grid")
    scorer.add_argument("--config", help="run configuration (JSON) whose ekf.b and arming are filled in")
    scorer.add_argument("--detector", help="the configuration's detector to score")
    scorer.add_argument("--peer", choices=["pca"], help="score the PCA T^2/Q monitor instead")
    scorer.add_argument("--pca_persistence", type=int, default=PCA_PERSISTENCE,
                        help="PCA: consecutive 20 ms blocks over a limit before an alarm (default 1)")
    scorer.add_argument("--tune_target", type=float, default=0.0,
                        help="tune --config per circuit with `hotfire tune` on the circuit's fault-free tune "
                             "runs for this many false alarms per hour, then score the tuned configuration")
    scorer.add_argument("--tune_args", default="", help="more flags for hotfire tune, e.g. '--keep t_det'")
    scorer.add_argument("--json", help="JSON output (default <out>/score_<config>.<detector>.json)")
    summarizer = commands.add_parser("summary", help="pool score JSONs into one Markdown table")
    summarizer.add_argument("json", nargs="+", help="score JSON files (written by score)")
    args = parser.parse_args(argv)
    if args.command == "generate":
        generate(args)
    elif args.command == "summary":
        summary(args)
    else:
        score(args)


if __name__ == "__main__":
    main()
