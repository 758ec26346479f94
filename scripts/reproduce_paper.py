#!/usr/bin/python3
"""Reproduce the paper's results on Hotfire's analogue of its reference test, in one command.

    /usr/bin/python3 scripts/reproduce_paper.py --hotfire build/clients/cli/hotfire \
        --out out/paper --doc docs/paper-reproduction.md [--quick] [--jobs 2]

Steps (each prints its progress):
  1. the paper's configurations (configs/paper/*.json, one file each, merged into one run
     configuration) on the committed reference run tests/data/reference_run: `hotfire detect`,
     `hotfire evaluate`, a detection table per configuration beside what the paper reports;
  2. the paper's figures of that run through scripts/plot_figures.py (skipped with a message if
     that script is missing); the ones the document shows are copied into docs/figures/paper/;
  3. the fault-free tuning study the unstated parameters were chosen on (RLS forgetting factor and
     reference window, the EKF's random walk on d and its initial d), on fault-free runs with
     their own seeds, and the fault-free behaviour of the engine's default RLS setting;
  4. a grid study: leak amplitude x operating point x seeds, plus fault-free runs at every
     operating point, with the same configurations (the baselines' limits scaled with the
     set-point), lambda swept for the delay-against-false-alarm curves;
  5. docs/paper-reproduction.md, written from the numbers above (re-running rewrites it).

--quick uses fewer seeds (3 instead of 10 in the grid, 2 instead of 5 in the tuning study).
Run with Debian's /usr/bin/python3 (numpy, matplotlib). Intermediate files go under --out;
recordings of the grid are deleted once scored.
"""

import argparse
import concurrent.futures
import copy
import json
import math
import os
import shutil
import subprocess
import sys
import threading
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "scripts"))

PAPER_DIR = os.path.join(REPO, "configs", "paper")
REFERENCE_RUN = os.path.join(REPO, "tests", "data", "reference_run")
FIGURES_DIR = os.path.join(REPO, "docs", "figures", "paper")
PLOT_SCRIPT = os.path.join(REPO, "scripts", "plot_figures.py")
NS = 1_000_000_000

# The paper's configurations, in the paper's order: file stem (= detector name), section,
# figures, and what the paper reports for its reference test (sections 7 and 8).
PAPER = [
    ("rls_std_tdet3", "7.1", "4, 5", "RLS", "std, t_det 3, lambda 2, alpha 0.97, theta 500",
     "event 1 approached (no flag), event 2 detected (lower limit violated)"),
    ("rls_std_tdet4", "7.1", "6", "RLS", "std, t_det 4, lambda 2, alpha 0.97, theta 500",
     "events 1 and 2 detected"),
    ("rls_max_lambda7", "7.2", "7, 8", "RLS", "max, t_det 1, lambda 7, alpha 0.97, theta 500",
     "event 2 detected; false alarm between 50 s and 55 s"),
    ("rls_max_theta10", "7.2", "9", "RLS", "max, t_det 1, lambda 4, alpha 0.97, theta 10",
     "flags as expected (events 1, 2 and the stop), no false alarm"),
    ("ekf_std_tdet3", "8.1", "10", "EKF", "std, t_det 3, lambda 2, alpha 0.97, theta 500",
     "no detection"),
    ("ekf_std_tdet1", "8.1", "11", "EKF", "std, t_det 1, lambda 2, alpha 0.97, theta 500",
     "stop transient detected; false alarms at 30 s and 50 s"),
    ("ekf_max_theta500", "8.2", "12", "EKF", "max, t_det 1, lambda 2, alpha 0.97, theta 500",
     "no detection"),
    ("ekf_max_theta10", "8.2", "13", "EKF", "max, t_det 1, lambda 2, alpha 0.97, theta 10",
     "not much improved (no clear detection)"),
]
BASELINES = [
    ("p_out_redline", "redline on p_out, +-5 % of nominal", "bench redlines missed the events (section 5)"),
    ("p_in_redline", "redline on p_in, +-5 % of nominal", "(as above)"),
    ("q_redline", "redline on q, +-5 % of nominal", "(as above)"),
    ("p_out_cusum", "CUSUM on p_out - 1 s mean, fixed delta 3.1 kPa, lambda 2", "not in the paper"),
]

# Event windows on the reference run (its labels: leak [37, 48.5] s, the leak closing over
# [48.3, 48.5] s; stop commanded at 56 s). Event 1 is the paper's 35-40 s "start of transient",
# which our leak starts at 37 s; event 2 its 48-49 s "back to nominal", scored up to the 1 s
# grace `hotfire evaluate` also uses.
LEAK_START_S, LEAK_CLOSE_S, LEAK_END_S = 37.0, 48.3, 48.5
EVENT1 = (37.0, 40.0)
EVENT2 = (48.3, 49.5)
STOP_S = 56.0

SETPOINTS_BAR = [40, 60, 80]
LEAK_FRACTIONS = [0.0025, 0.005, 0.01, 0.02]
GRID_SEEDS, GRID_SEEDS_QUICK = list(range(11, 21)), list(range(11, 14))
TUNING_SEEDS, TUNING_SEEDS_QUICK = list(range(101, 106)), [101, 102]
NOMINAL_SEED = 100  # the "previous firing" a bench takes its nominal operating point from
MAX_DETECTORS = 64  # per run configuration (RunMonitor::Create refuses more)

# Tuning study candidates (fault-free runs only).
RLS_FORGETTING = [0.3, 0.5, 0.6, 0.7, 0.8, 0.9, 0.99, 0.999]
RLS_WINDOWS = [250, 500, 750, 1000]
EKF_WALKS = [1e-6, 3e-6, 1e-5, 3e-5, 1e-4]
# Lambda sweeps for the delay-against-false-alarm curves: (family label, base detector).
SWEEPS = [("RLS std t_det 3", "rls_std_tdet3"), ("RLS max theta 500", "rls_max_lambda7"),
          ("RLS max theta 10", "rls_max_theta10"), ("EKF std t_det 3", "ekf_std_tdet3"),
          ("EKF max theta 500", "ekf_max_theta500"), ("fixed-delta CUSUM", "p_out_cusum")]
SWEEP_LAMBDAS = [1, 2, 4, 7, 10, 15, 25]


def log(message):
    print(message, flush=True)


# ---------------------------------------------------------------------------------------------
# Running hotfire.

class Hotfire:
    def __init__(self, path):
        self.path = os.path.abspath(path)
        if not os.access(self.path, os.X_OK):
            sys.exit(f"reproduce_paper: --hotfire {path}: not an executable (build it first: "
                     "cmake -S . -B build -G Ninja && cmake --build build -j2 --target hotfire)")

    def run(self, command, **flags):
        args = [self.path, command] + [f"--{k}={v}" for k, v in flags.items()]
        done = subprocess.run(args, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(args)}\nexit {done.returncode}: {done.stderr.strip()}")
        return done.stdout

    def simulate(self, out_dir, seed, leak_fraction, setpoint_bar):
        self.run("simulate", out_dir=out_dir, seed=seed, leak_fraction=leak_fraction,
                 setpoint_bar=setpoint_bar, quiet="true")

    def detect(self, recording, config, out_dir, outputs=True):
        flags = dict(recording=recording, config=config, out_dir=out_dir, quiet="true")
        if not outputs:
            flags["outputs"] = "none"
        self.run("detect", **flags)
        return os.path.join(out_dir, "episodes.csv")

    def evaluate(self, recording, labels, episodes, detectors):
        text = self.run("evaluate", recording=recording, labels=labels, episodes=episodes,
                        detector=",".join(detectors), format="json")
        return {d["detector"]: d for d in json.loads(text)["detectors"]}


def read_episodes(path):
    """[(detector, direction, start_s, end_s)] from episodes.csv."""
    out = []
    with open(path) as f:
        next(f)
        for line in f:
            cells = line.strip().split(",")
            if len(cells) == 5:
                out.append((cells[0], cells[1], int(cells[3]) / NS, int(cells[4]) / NS))
    return out


def parallel(jobs, tasks, what):
    """Runs callables on `jobs` threads (each one drives a hotfire process), printing progress."""
    results = [None] * len(tasks)
    lock = threading.Lock()
    done = [0]
    start = time.monotonic()
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(task): i for i, task in enumerate(tasks)}
        for future in concurrent.futures.as_completed(futures):
            results[futures[future]] = future.result()
            with lock:
                done[0] += 1
                if done[0] % max(1, len(tasks) // 20) == 0 or done[0] == len(tasks):
                    log(f"  {what}: {done[0]}/{len(tasks)} runs ({time.monotonic() - start:.0f} s)")
    return results


# ---------------------------------------------------------------------------------------------
# Configurations.

def load_paper_configs():
    """The merged run configuration of configs/paper/*.json (one detector list, shared channels
    and arming, which must agree), and the file each detector came from."""
    merged, source = None, {}
    stems = [p[0] for p in PAPER] + ["baselines"]
    extra = sorted(set(f[:-5] for f in os.listdir(PAPER_DIR) if f.endswith(".json")) - set(stems))
    for stem in stems + extra:
        path = os.path.join(PAPER_DIR, stem + ".json")
        with open(path) as f:
            config = json.load(f)
        if merged is None:
            merged = copy.deepcopy(config)
            merged["run_id"] = "paper configurations (merged from configs/paper)"
            merged["detectors"] = []
        for key in ("sample_rate_hz", "ambient_pressure_pa", "channels", "arming"):
            if config.get(key) != merged.get(key):
                sys.exit(f"reproduce_paper: {path}: '{key}' differs from the other files of configs/paper")
        for det in config["detectors"]:
            source[det["name"]] = os.path.relpath(path, REPO)
            merged["detectors"].append(det)
    return merged, source


def detector(config, name):
    for det in config["detectors"]:
        if det["name"] == name:
            return det
    raise KeyError(name)


def write_json(path, value):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(value, f, indent=1)
    return path


def arming_window(config):
    """(armed from, disarmed at) in seconds, from a schedule of global commands."""
    on = [c["t_s"] for c in config["arming"] if c.get("armed", True) and not c.get("detector")]
    off = [c["t_s"] for c in config["arming"] if not c.get("armed", True) and not c.get("detector")]
    start = min(on)
    return start, min([t for t in off if t > start], default=math.inf)


# ---------------------------------------------------------------------------------------------
# Step 1: the reference run.

def event_summary(episodes, name, armed):
    """The paper's events on the reference run for one detector, from its episodes."""
    mine = [e for e in episodes if e[0] == name]
    starts = sorted(e[2] for e in mine)
    e1 = [s for s in starts if EVENT1[0] <= s <= EVENT1[1]]
    e2 = [s for s in starts if EVENT2[0] <= s <= EVENT2[1]]
    during = [s for s in starts if EVENT1[1] < s < EVENT2[0]]
    flagged = sum(e[3] - e[2] + 0.001 for e in mine)
    return {
        "episodes": len(mine),
        "e1_delay": e1[0] - LEAK_START_S if e1 else None,
        "e2_delay": e2[0] - LEAK_END_S if e2 else None,
        "during": len(during),
        "flagged_s": flagged,
        "directions": sorted(set(e[1] for e in mine if EVENT1[0] <= e[2] <= EVENT2[1])),
        "false_alarm_starts": [s for s in starts if not (EVENT1[0] <= s <= EVENT2[1]) and armed[0] <= s < armed[1]],
    }


def run_reference(hotfire, merged, out, run_dir=REFERENCE_RUN):
    log(f"step 1: the paper's configurations on the reference run ({os.path.relpath(run_dir, REPO)})")
    ref_dir = os.path.join(out, "reference")
    config_path = write_json(os.path.join(ref_dir, "paper_configs.json"), merged)
    recording = os.path.join(run_dir, "recording.csv")
    labels = os.path.join(run_dir, "labels.csv")
    episodes_path = hotfire.detect(recording, config_path, ref_dir)
    names = [d["name"] for d in merged["detectors"]]
    scores = hotfire.evaluate(recording, labels, episodes_path, names)
    episodes = read_episodes(episodes_path)
    armed = arming_window(merged)
    rows = []
    for name in names:
        ev = event_summary(episodes, name, armed)
        rows.append((name, ev, scores[name]))
    return {"dir": ref_dir, "run_dir": run_dir, "rows": rows, "episodes_path": episodes_path,
            "outputs_path": os.path.join(ref_dir, "outputs.csv"), "config_path": config_path, "armed": armed}


def fmt(value, digits=2, none="-"):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return none
    return f"{value:.{digits}f}"


def reference_table(ref):
    paper = {p[0]: p for p in PAPER}
    base = {b[0]: b for b in BASELINES}
    lines = ["| configuration | paper (its reference test) | Hotfire: event 1 (37-40 s) | alarms during leak | "
             "event 2 (48.3-49.5 s) | false alarms (times, s) | flagged s | F1 | FAR % | MAR % | NAB std |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, ev, sc in ref["rows"]:
        claim = paper[name][5] if name in paper else base[name][2]
        e1 = f"yes, +{ev['e1_delay']:.2f} s" if ev["e1_delay"] is not None else "no"
        e2 = f"yes, {ev['e2_delay']:+.2f} s" if ev["e2_delay"] is not None else "no"
        fa = ev["false_alarm_starts"]
        fa_text = str(len(fa)) if not fa else f"{len(fa)} ({', '.join(f'{s:.1f}' for s in fa[:4])}{', ...' if len(fa) > 4 else ''})"
        pw = sc["pointwise"]
        nab = sc["nab"]["scores"].get("standard")
        lines.append(f"| `{name}` | {claim} | {e1} | {ev['during']} | {e2} | {fa_text} | {ev['flagged_s']:.2f} | "
                     f"{fmt(pw['f1'], 3)} | {fmt(pw['far_percent'])} | {fmt(pw['mar_percent'])} | {fmt(nab, 1)} |")
    return "\n".join(lines)


def print_reference(ref):
    paper = {p[0]: p for p in PAPER}
    log(f"{'configuration':18s} {'E1 delay':>9s} {'during':>6s} {'E2 delay':>9s} {'FA':>4s} {'F1':>6s} "
        f"{'NAB':>6s}   paper")
    for name, ev, sc in ref["rows"]:
        claim = paper[name][5] if name in paper else ""
        log(f"{name:18s} {fmt(ev['e1_delay']):>9s} {ev['during']:6d} {fmt(ev['e2_delay']):>9s} "
            f"{len(ev['false_alarm_starts']):4d} {fmt(sc['pointwise']['f1'], 3):>6s} "
            f"{fmt(sc['nab']['scores'].get('standard'), 1):>6s}   {claim}")


# ---------------------------------------------------------------------------------------------
# Step 2: figures.

def plot(args_list, what):
    if not os.path.exists(PLOT_SCRIPT):
        log(f"  figures skipped: {os.path.relpath(PLOT_SCRIPT, REPO)} is missing (it comes with main: "
            "git merge main)")
        return False
    done = subprocess.run([sys.executable, PLOT_SCRIPT] + args_list, capture_output=True, text=True)
    if done.returncode != 0:
        log(f"  figures for {what} failed (exit {done.returncode}): {done.stderr.strip()[-2000:]}")
        return False
    return True


def copy_figure(src_dir, name, dest_name):
    src = os.path.join(src_dir, name)
    if not os.path.exists(src):
        log(f"  missing figure {src}")
        return None
    os.makedirs(FIGURES_DIR, exist_ok=True)
    shutil.copyfile(src, os.path.join(FIGURES_DIR, dest_name))
    return dest_name


def reference_figures(ref, merged, copy_to_docs=True):
    log("step 2: the paper's figures of the reference run (scripts/plot_figures.py)")
    fig_dir = os.path.join(ref["dir"], "figures")
    names = [p[0] for p in PAPER] + ["p_out_cusum", "p_out_redline"]
    ok = plot(["--recording", os.path.join(ref["run_dir"], "recording.csv"),
               "--labels", os.path.join(ref["run_dir"], "labels.csv"),
               "--outputs", ref["outputs_path"], "--episodes", ref["episodes_path"],
               "--config", ref["config_path"], "--out_dir", fig_dir, "--detectors", ",".join(names), "--summary",
               "--title", "reference run"], "the reference run")
    shown = {}
    if ok and copy_to_docs:
        for src, dest in [("signals.png", "signals.png"), ("flags_overview.png", "flags_overview.png"),
                          ("residual_rls_std_tdet3.png", "residual_rls_std_tdet3.png"),
                          ("residual_rls_max_lambda7.png", "residual_rls_max_lambda7.png"),
                          ("residual_ekf_std_tdet3.png", "residual_ekf_std_tdet3.png"),
                          ("residual_ekf_max_theta500.png", "residual_ekf_max_theta500.png")]:
            shown[src] = copy_figure(fig_dir, src, dest)
    return shown


# ---------------------------------------------------------------------------------------------
# Step 3: fault-free tuning study.

def rls_candidate(base, f, n):
    det = copy.deepcopy(base)
    det["rls"]["forgetting_factor"] = f
    det["rls"]["reference"] = {"kind": "REFERENCE_KIND_ROLLING_MEAN", "window": {"samples": n}}
    det["name"] = f"{base['name']}__f{f}_N{n}"
    return det


def ekf_candidate(base, walk, explicit_d0):
    det = copy.deepcopy(base)
    det["ekf"]["d_relative_random_walk"] = walk
    if not explicit_d0:
        det["ekf"].pop("initial_d", None)
    det["name"] = f"{base['name']}__w{walk:g}_d0{'cfg' if explicit_d0 else 'auto'}"
    return det


def fault_free_rate(episodes, name, armed_s_total, armed):
    """(false alarms per hour, percentage of the armed time flagged) of one detector."""
    mine = [e for e in episodes if e[0] == name and armed[0] <= e[2] < armed[1]]
    flagged = sum(e[3] - e[2] + 0.001 for e in mine)
    return 3600.0 * len(mine) / armed_s_total, 100.0 * flagged / armed_s_total


def tuning_study(hotfire, merged, out, seeds, jobs):
    log(f"step 3: fault-free tuning study ({len(seeds)} seeds x {len(SETPOINTS_BAR)} set-points, no leak)")
    tune_dir = os.path.join(out, "tuning")
    study = copy.deepcopy(merged)
    study["run_id"] = "fault-free tuning study"
    rls_bases = [detector(merged, n) for n in ("rls_std_tdet3", "rls_std_tdet4", "rls_max_lambda7", "rls_max_theta10")]
    ekf_base = detector(merged, "ekf_std_tdet3")
    study["detectors"] = ([rls_candidate(b, f, n) for b in rls_bases for f in RLS_FORGETTING for n in RLS_WINDOWS] +
                          [ekf_candidate(ekf_base, w, d0) for w in EKF_WALKS for d0 in (False, True)])
    # A run configuration holds at most MAX_DETECTORS detectors (RunMonitor): split the study.
    config_paths = []
    for i in range(0, len(study["detectors"]), MAX_DETECTORS):
        part = dict(study, detectors=study["detectors"][i:i + MAX_DETECTORS])
        config_paths.append(write_json(os.path.join(tune_dir, f"study_{len(config_paths)}.json"), part))
    armed = arming_window(merged)

    def one(setpoint, seed):
        run_dir = os.path.join(tune_dir, f"sp{setpoint}_seed{seed}")
        hotfire.simulate(run_dir, seed, 0.0, setpoint)
        episodes = []
        for k, config_path in enumerate(config_paths):
            episodes += read_episodes(hotfire.detect(os.path.join(run_dir, "recording.csv"), config_path,
                                                     os.path.join(run_dir, f"part{k}"), outputs=False))
        for f in ("recording.csv", "truth.csv"):
            os.remove(os.path.join(run_dir, f))
        return episodes

    tasks = [(lambda sp=sp, s=s: one(sp, s)) for sp in SETPOINTS_BAR for s in seeds]
    all_episodes = parallel(jobs, tasks, "tuning")
    episodes = [e for run in all_episodes for e in run]
    armed_total = len(tasks) * (armed[1] - armed[0])
    rates = {d["name"]: fault_free_rate(episodes, d["name"], armed_total, armed) for d in study["detectors"]}

    # The fault-free behaviour of the chosen settings and of the engine's default RLS (f 0.999,
    # 1000-sample reference), with per-sample outputs, on one fault-free run at 60 bar.
    log("  fault-free run with per-sample outputs (chosen settings and the engine's default RLS)")
    show = copy.deepcopy(merged)
    slow = rls_candidate(detector(merged, "rls_std_tdet3"), 0.999, 1000)
    slow["name"] = "rls_default_f0.999_N1000"
    show["detectors"] = [slow, detector(merged, "rls_std_tdet3"), detector(merged, "ekf_std_tdet3"),
                         ekf_candidate(ekf_base, ekf_base["ekf"]["d_relative_random_walk"], False)]
    show["detectors"][-1]["name"] = "ekf_std_tdet3_d0auto"
    show_dir = os.path.join(tune_dir, "fault_free_60bar")
    show_path = write_json(os.path.join(show_dir, "config.json"), show)
    hotfire.simulate(show_dir, seeds[0], 0.0, 60)
    hotfire.detect(os.path.join(show_dir, "recording.csv"), show_path, show_dir)
    detail = fault_free_detail(os.path.join(show_dir, "outputs.csv"), armed)
    figures = {}
    ok = plot(["--labels", os.path.join(show_dir, "labels.csv"), "--outputs", os.path.join(show_dir, "outputs.csv"),
               "--episodes", os.path.join(show_dir, "episodes.csv"), "--out_dir", os.path.join(show_dir, "figures"),
               "--title", f"fault-free run (seed {seeds[0]}, 60 bar)"], "the fault-free run")
    if ok:
        for det in ("rls_default_f0.999_N1000", "rls_std_tdet3"):
            figures[det] = copy_figure(os.path.join(show_dir, "figures"), f"residual_{det}.png",
                                       f"faultfree_residual_{det}.png")
    os.remove(os.path.join(show_dir, "recording.csv"))
    return {"rates": rates, "runs": len(tasks), "armed_total_s": armed_total, "detail": detail, "figures": figures,
            "seeds": seeds}


def fault_free_detail(outputs_path, armed):
    import hotfire_csv
    outputs = hotfire_csv.read_outputs(outputs_path)
    t = (outputs.time_ns - outputs.time_ns[0]) / NS
    detail = {}
    for block in outputs.detectors:
        segments = []
        for lo, hi in [(armed[0], 15.0), (15.0, 35.0), (35.0, armed[1])]:
            m = (t >= lo) & (t < hi) & block.monitoring
            r, d = block.residual[m], block.delta[m]
            segments.append({"lo": lo, "hi": hi, "mean_r": float(np.mean(r)), "std_r": float(np.std(r)),
                             "mean_delta": float(np.mean(d)),
                             "mean_nis": float(np.nanmean(block.nis[m])) if np.any(np.isfinite(block.nis[m])) else None})
        m = block.monitoring
        first = np.flatnonzero(np.isfinite(block.covariance))
        # EKF: P(0) on d is (initial_d_relative_std d0)^2 = (0.1 d0)^2 with the default.
        d0 = float(np.sqrt(block.covariance[first[0]]) / 0.1) if block.name.startswith("ekf") and first.size else None
        detail[block.name] = {"segments": segments, "d0": d0, "flagged_s": float(np.sum(block.flag_s1[m] | block.flag_s2[m])) / 1000.0,
                              "monitored_s": float(np.sum(m)) / 1000.0}
    return detail


def tuning_tables(tuning, merged):
    rates = tuning["rates"]
    rls_names = ("rls_std_tdet3", "rls_std_tdet4", "rls_max_lambda7", "rls_max_theta10")
    chosen_f = detector(merged, "rls_std_tdet3")["rls"]["forgetting_factor"]
    chosen_n = detector(merged, "rls_std_tdet3")["rls"]["reference"]["window"]["samples"]
    head = "| forgetting factor f (memory) | " + " | ".join(f"N = {n}" for n in RLS_WINDOWS) + " |"
    lines = [head, "|---|" + "---|" * len(RLS_WINDOWS)]
    for f in RLS_FORGETTING:
        cells = []
        for n in RLS_WINDOWS:
            per = [rates[f"{b}__f{f}_N{n}"] for b in rls_names]
            cell = " / ".join(f"{r[0]:.0f}" for r in per) + f" ({per[0][1]:.1f} %)"
            if f == chosen_f and n == chosen_n:
                cell = f"**{cell}** (chosen)"
            cells.append(cell)
        memory = 1.0 / (1.0 - f)
        lines.append(f"| {f} ({memory:.3g} samples) | " + " | ".join(cells) + " |")
    rls_table = "\n".join(lines)

    ekf = detector(merged, "ekf_std_tdet3")["ekf"]
    lines = ["| random walk of d per sample (relative) | d0 from the first valid sample (at rest) | "
             f"d0 = {ekf['initial_d']:.3g} (b c0, configured) |", "|---|---|---|"]
    for w in EKF_WALKS:
        auto = rates[f"ekf_std_tdet3__w{w:g}_d0auto"]
        cfg = rates[f"ekf_std_tdet3__w{w:g}_d0cfg"]
        mark = " (chosen)" if w == ekf["d_relative_random_walk"] else ""
        lines.append(f"| {w:g}{mark} | {auto[0]:.0f} ({auto[1]:.1f} %) | {cfg[0]:.0f} ({cfg[1]:.1f} %) |")
    ekf_table = "\n".join(lines)

    lines = ["| detector (fault-free, 60 bar) | span (s) | mean r | std r | mean delta | mean NIS |", "|---|---|---|---|---|---|"]
    for name, d in tuning["detail"].items():
        for seg in d["segments"]:
            lines.append(f"| `{name}` | {seg['lo']:.1f}-{seg['hi']:.1f} | {seg['mean_r']:.3g} | {seg['std_r']:.3g} | "
                         f"{seg['mean_delta']:.3g} | {fmt(seg['mean_nis'])} |")
    detail_table = "\n".join(lines)
    flagged = ", ".join(f"`{n}` {d['flagged_s']:.1f} s of {d['monitored_s']:.1f} s" for n, d in tuning["detail"].items())
    d0_auto = tuning["detail"]["ekf_std_tdet3_d0auto"]["d0"]
    return rls_table, ekf_table, detail_table, flagged, d0_auto


# ---------------------------------------------------------------------------------------------
# Step 4: grid study.

def nominal_points(hotfire, out):
    """Mean p_in, p_out, q over the steady firing [10, 50] s of a fault-free run at each set-point:
    the nominal operating point a bench takes from a previous firing at that point."""
    import hotfire_csv
    nominal = {}
    for sp in SETPOINTS_BAR:
        run_dir = os.path.join(out, "grid", f"nominal_sp{sp}")
        hotfire.simulate(run_dir, NOMINAL_SEED, 0.0, sp)
        rec = hotfire_csv.read_recording(os.path.join(run_dir, "recording.csv"))
        t = (rec.time_ns - rec.time_ns[0]) / NS
        m = (t >= 10) & (t <= 50)
        nominal[sp] = {ch: float(np.mean(rec.channels[ch][m])) for ch in ("p_in", "p_out", "q")}
        # Spread of the fixed-delta CUSUM's residual there: p_out minus the mean of the preceding
        # 1000 samples (its 1 s rolling reference).
        p = rec.channels["p_out"]
        sums = np.concatenate([[0.0], np.cumsum(p)])
        reference = (sums[1000:-1] - sums[:-1001]) / 1000.0
        residual = p[1000:] - reference
        nominal[sp]["p_out_residual_std"] = float(np.std(residual[m[1000:]]))
        shutil.rmtree(run_dir)
    return nominal


def grid_config(merged, nominal, setpoint):
    """The same paper configurations at every set-point; the baselines re-set for it as a bench
    would: redline limits scaled with the nominal value of their channel, the fixed delta with the
    spread of its residual on the nominal run (3 sigma at every point, as at 60 bar). The 60 bar
    fixed CUSUM is also kept unchanged (p_out_cusum_60bar), and the lambda sweeps are added."""
    config = copy.deepcopy(merged)
    config["run_id"] = f"grid at {setpoint} bar"
    ref, here = nominal[60], nominal[setpoint]
    for det in config["detectors"]:
        if "redline" in det:
            ch = det["redline"]["channel"]
            scale = here[ch] / ref[ch]
            for side in ("low", "high"):
                if side in det["redline"]:
                    det["redline"][side] *= scale
    base_cusum = detector(config, "p_out_cusum")
    unscaled = copy.deepcopy(base_cusum)
    unscaled["name"] = "p_out_cusum_60bar"
    base_cusum["delta"]["fixed_delta"] *= here["p_out_residual_std"] / ref["p_out_residual_std"]
    config["detectors"].append(unscaled)
    for _, base in SWEEPS:
        for lam in SWEEP_LAMBDAS:
            det = copy.deepcopy(detector(config, base))
            det["name"] = f"{base}__lambda{lam}"
            det["cusum"]["threshold_factor"] = lam
            config["detectors"].append(det)
    return config


def grid_study(hotfire, merged, out, seeds, jobs):
    log(f"step 4: grid study ({len(LEAK_FRACTIONS)} leak amplitudes + fault-free x {len(SETPOINTS_BAR)} set-points "
        f"x {len(seeds)} seeds)")
    grid_dir = os.path.join(out, "grid")
    nominal = nominal_points(hotfire, out)
    configs = {sp: write_json(os.path.join(grid_dir, f"config_sp{sp}.json"), grid_config(merged, nominal, sp))
               for sp in SETPOINTS_BAR}
    names = [d["name"] for d in json.load(open(configs[60]))["detectors"]]

    def one(sp, leak, seed):
        run_dir = os.path.join(grid_dir, f"sp{sp}_leak{leak:g}_seed{seed}")
        hotfire.simulate(run_dir, seed, leak, sp)
        recording = os.path.join(run_dir, "recording.csv")
        episodes = hotfire.detect(recording, configs[sp], run_dir, outputs=False)
        scores = hotfire.evaluate(recording, os.path.join(run_dir, "labels.csv"), episodes, names)
        for f in ("recording.csv", "truth.csv"):
            os.remove(os.path.join(run_dir, f))
        slim = {n: {"faults": [{"detected": f["detected"], "delay_s": f["delay_s"]} for f in s["faults"]],
                    "false_alarms": s["false_alarms"], "fault_free_s": s["fault_free_s"]} for n, s in scores.items()}
        return (sp, leak, seed, slim)

    tasks = [(lambda sp=sp, lk=lk, s=s: one(sp, lk, s)) for sp in SETPOINTS_BAR for lk in [0.0] + LEAK_FRACTIONS
             for s in seeds]
    results = parallel(jobs, tasks, "grid")
    return {"results": results, "names": names, "nominal": nominal, "configs": configs, "seeds": seeds}


def summarize(results, name, setpoints, leak):
    """Pooled as SummarizeDetections does: POD = detected / faults, mean delay over all detected
    faults, false alarms per hour over the fault-free runs' fault-free time."""
    faults = detected = 0
    delays = []
    fa = 0
    fa_s = 0.0
    for sp, lk, _, scores in results:
        if sp not in setpoints:
            continue
        s = scores[name]
        if lk == 0.0:
            fa += s["false_alarms"]
            fa_s += s["fault_free_s"]
        elif lk == leak:
            for f in s["faults"]:
                faults += 1
                if f["detected"]:
                    detected += 1
                    delays.append(f["delay_s"])
    return {"pod": detected / faults if faults else math.nan,
            "delay": float(np.mean(delays)) if delays else math.nan,
            "far": 3600.0 * fa / fa_s if fa_s > 0 else math.nan}


def grid_tables(grid):
    results = grid["results"]
    names = [p[0] for p in PAPER] + ["p_out_redline", "p_in_redline", "q_redline", "p_out_cusum", "p_out_cusum_60bar"]
    head = ("| configuration | false alarms/h at " + " / ".join(f"{sp}" for sp in SETPOINTS_BAR) + " bar | " +
            " | ".join(f"leak {100 * lk:g} %: POD, mean delay" for lk in LEAK_FRACTIONS) + " |")
    lines = [head, "|---|---|" + "---|" * len(LEAK_FRACTIONS)]
    for name in names:
        far = " / ".join(fmt(summarize(results, name, [sp], 0.0)["far"], 0) for sp in SETPOINTS_BAR)
        cells = []
        for lk in LEAK_FRACTIONS:
            s = summarize(results, name, SETPOINTS_BAR, lk)
            cells.append(f"{fmt(s['pod'])}, {fmt(s['delay'], 2)} s" if s["pod"] > 0 else f"{fmt(s['pod'])}")
        lines.append(f"| `{name}` | {far} | " + " | ".join(cells) + " |")
    overall = "\n".join(lines)

    lk = 0.01
    head = "| configuration | " + " | ".join(f"{sp} bar: POD, delay" for sp in SETPOINTS_BAR) + " |"
    lines = [head, "|---|" + "---|" * len(SETPOINTS_BAR)]
    for name in names:
        cells = []
        for sp in SETPOINTS_BAR:
            s = summarize(results, name, [sp], lk)
            cells.append(f"{fmt(s['pod'])}, {fmt(s['delay'], 2)} s" if s["pod"] > 0 else fmt(s["pod"]))
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    per_setpoint = "\n".join(lines)
    return overall, per_setpoint


def grid_figures(grid, out):
    """grid_curves.png: probability of detection (top) and mean delay (bottom) against the
    false-alarm rate on the fault-free runs, one curve per family with lambda swept, one column
    per leak amplitude, pooled over the set-points."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    results = grid["results"]
    fig, axes = plt.subplots(2, len(LEAK_FRACTIONS), figsize=(13, 6.2), sharex=True, sharey="row", dpi=100)
    for col, lk in enumerate(LEAK_FRACTIONS):
        for label, base in SWEEPS:
            points = []
            for lam in SWEEP_LAMBDAS:
                name = f"{base}__lambda{lam}"
                s = summarize(results, name, SETPOINTS_BAR, lk)
                points.append((summarize(results, name, SETPOINTS_BAR, 0.0)["far"], s["pod"], s["delay"], lam))
            for row, key in ((0, 1), (1, 2)):
                ax = axes[row][col]
                pts = [p for p in points if math.isfinite(p[key])]
                line, = ax.plot([p[0] for p in pts], [p[key] for p in pts], marker="o", ms=3, lw=1,
                                label=label if (row, col) == (0, 0) else None)
                for p in pts:
                    ax.annotate(f"{p[3]}", (p[0], p[key]), fontsize=5.5, color=line.get_color(),
                                xytext=(2, 1), textcoords="offset points")
        axes[0][col].set_title(f"leak {100 * lk:g} % of the flow", fontsize=9)
        axes[1][col].set_xlabel("false alarms per hour, fault-free runs", fontsize=8)
        for row in (0, 1):
            ax = axes[row][col]
            ax.set_xscale("symlog", linthresh=10)
            ax.set_xlim(-1, 3e4)
            ax.grid(True, lw=0.3)
            ax.tick_params(labelsize=7)
    axes[0][0].set_ylabel("probability of detection", fontsize=8)
    axes[1][0].set_ylabel("mean delay of the detected (s)", fontsize=8)
    fig.legend(loc="lower center", ncol=len(SWEEPS), fontsize=7, frameon=False)
    fig.suptitle("Grid study: each curve sweeps lambda (labels on the points); pooled over "
                 f"{', '.join(str(s) for s in SETPOINTS_BAR)} bar", fontsize=9)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    path = os.path.join(out, "grid_curves.png")
    fig.savefig(path)
    plt.close(fig)
    os.makedirs(FIGURES_DIR, exist_ok=True)
    shutil.copyfile(path, os.path.join(FIGURES_DIR, "grid_curves.png"))
    return ["grid_curves.png"]


# ---------------------------------------------------------------------------------------------
# Step 5: the document.

def figure_md(name, caption):
    if not name:
        return f"*(figure not generated: {caption})*"
    return f"![{caption}](figures/paper/{name})\n\n*{caption}*"


def write_doc(path, args, merged, source, ref, shown, tuning, grid, elapsed):
    rls = detector(merged, "rls_std_tdet3")["rls"]
    ekf = detector(merged, "ekf_std_tdet3")["ekf"]
    armed = ref["armed"]
    rls_table, ekf_table, detail_table, flagged, d0_auto = tuning_tables(tuning, merged)
    overall, per_setpoint = grid_tables(grid)
    curves = grid_figures(grid, args.out)
    nominal = grid["nominal"]
    nominal_rows = "\n".join(
        f"| {sp} | {n['p_in'] / 1e5:.2f} | {n['p_out'] / 1e5:.2f} | {n['q']:.3f} | "
        f"{detector(json.load(open(grid['configs'][sp])), 'p_out_redline')['redline']['low'] / 1e5:.2f} - "
        f"{detector(json.load(open(grid['configs'][sp])), 'p_out_redline')['redline']['high'] / 1e5:.2f} | "
        f"{detector(json.load(open(grid['configs'][sp])), 'p_out_cusum')['delta']['fixed_delta']:.0f} |"
        for sp, n in nominal.items())
    files = "\n".join(f"| `{p[0]}` | [`{source[p[0]]}`](../{source[p[0]]}) | {p[1]} | {p[2]} | {p[3]}, {p[4]} |" for p in PAPER)
    quick = " (--quick: fewer seeds)" if args.quick else ""
    cmd = ("/usr/bin/python3 scripts/reproduce_paper.py --hotfire build/clients/cli/hotfire "
           "--out out/paper --doc docs/paper-reproduction.md")
    text = DOC_TEMPLATE.format(
        command=cmd, elapsed=f"{elapsed / 60:.1f}", quick=quick, files=files,
        armed_from=armed[0], armed_to=armed[1], f=rls["forgetting_factor"],
        memory=1 / (1 - rls["forgetting_factor"]), n=rls["reference"]["window"]["samples"],
        b=f"{ekf['b']:.3g}", d0=f"{ekf['initial_d']:.3g}", d0_auto=f"{d0_auto:.3g}",
        d0_ratio=f"{ekf['initial_d'] / d0_auto:.0f}", walk=f"{ekf['d_relative_random_walk']:g}",
        reference_table=reference_table(ref),
        fig_signals=figure_md(shown.get("signals.png"), "Reference run: measured signals and labelled events (paper Fig. 1-3)"),
        fig_rls_std=figure_md(shown.get("residual_rls_std_tdet3.png"),
                              "rls_std_tdet3: residual c_hat - mean and +-delta (paper Fig. 4)"),
        fig_rls_max=figure_md(shown.get("residual_rls_max_lambda7.png"),
                              "rls_max_lambda7: residual and +-delta, maximum method (paper Fig. 7)"),
        fig_ekf_std=figure_md(shown.get("residual_ekf_std_tdet3.png"),
                              "ekf_std_tdet3: Kalman residual (prediction - measurement) and +-delta (paper Fig. 10)"),
        fig_ekf_max=figure_md(shown.get("residual_ekf_max_theta500.png"),
                              "ekf_max_theta500: Kalman residual and +-delta, maximum method (paper Fig. 12)"),
        fig_overview=figure_md(shown.get("flags_overview.png"),
                               "Flags of every configuration on the reference run (paper Fig. 5, 6, 8, 9, 11, 13)"),
        fig_trap=figure_md(tuning["figures"].get("rls_default_f0.999_N1000"),
                           "Fault-free run, the engine's default RLS (f 0.999, 1000-sample reference): the residual is the drift"),
        fig_chosen=figure_md(tuning["figures"].get("rls_std_tdet3"),
                             f"Fault-free run, the chosen RLS (f {rls['forgetting_factor']}, {rls['reference']['window']['samples']}-sample reference)"),
        fig_curves=figure_md(curves[0] if curves else None,
                             "Grid: probability of detection and mean delay against false alarms per hour, lambda swept"),
        tuning_runs=tuning["runs"], tuning_seeds=", ".join(str(s) for s in tuning["seeds"]),
        tuning_minutes=f"{tuning['armed_total_s'] / 60:.1f}",
        rls_table=rls_table, ekf_table=ekf_table, detail_table=detail_table, flagged=flagged,
        grid_seeds=f"{grid['seeds'][0]}-{grid['seeds'][-1]}", grid_n=len(grid["seeds"]),
        grid_runs=len(grid["results"]), nominal_seed=NOMINAL_SEED, nominal_rows=nominal_rows,
        overall=overall, per_setpoint=per_setpoint,
        leaks=", ".join(f"{100 * lk:g} %" for lk in LEAK_FRACTIONS), setpoints=", ".join(str(s) for s in SETPOINTS_BAR),
        lambdas=", ".join(str(x) for x in SWEEP_LAMBDAS))
    with open(path, "w") as f:
        f.write(text)
    log(f"wrote {path}")


DOC_TEMPLATE = """# The paper's results on Hotfire's analogue of its test

<!-- Generated by scripts/reproduce_paper.py: edit the script, not this file. -->

This page runs the detector configurations of Iannetti et al. (the paper in `../shared/seed/`,
sections 7 and 8) on **our analogue of the paper's reference test**: a simulated firing of one
water-cooling section (`hotfire simulate`, [simulator.md](simulator.md)) with a 0.5 % leak between
the paper's events 1 and 2. It is **not Mascotte data**, which are not public: the noise levels,
the leak and its fluctuations, the thermal drift are our simulator's, chosen before any detection
result existed. Agreement with the paper is therefore about behaviour (which method sees what, and
why), not about numbers.

Reproduce everything on this page (about {elapsed} min on 2 cores here{quick}):

    {command}

`--quick` uses 3 seeds instead of 10 in the grid. Parameters the paper does not state, and why they
have the values below, are in [parameters.md](parameters.md).

## Configurations

One JSON run configuration per configuration the paper tried, in `configs/paper/`; the script merges
them (they share channels and arming) into one run so that one `hotfire detect` runs them all.

| detector | file | paper section | figures | residual, delta |
|---|---|---|---|---|
{files}
| `p_out_redline`, `p_in_redline`, `q_redline`, `p_out_cusum` | [`configs/paper/baselines.json`](../configs/paper/baselines.json) | 2, 5 | - | redlines at +-5 % of the nominal value; CUSUM with a fixed delta on p_out minus its 1 s mean |

Every detector is **disarmed outside {armed_from:g}-{armed_to:g} s** by the configuration's `arming`
schedule, as a bench sequence commands it: the start-up (ramp to 3.5 s, ignition, settling, labelled
to 5.5 s) and the stop from 56 s are commanded transients, not faults. So the paper's event 3 (the
stop transient at 56 s), which its detectors "detected", is not scored here: a disarmed detector
holds its sums at 0 and cannot flag it, which is what a bench wants of a commanded stop.

## 1. The reference run (tests/data/reference_run, seed 1)

Events as scored here: **event 1** = the first alarm starting in [37, 40] s (the leak opens at 37 s
over 1 s; the paper's event 1 is "35 s < t < 40 s"), delay from 37 s; **event 2** = the first alarm
starting in [48.3, 49.5] s (the leak closes over [48.3, 48.5] s; the paper's "48 s < t < 49 s",
with the 1 s grace `hotfire evaluate` uses), delay from 48.5 s; **alarms during the leak** start in
(40, 48.3) s; **false alarms** start outside [37, 49.5] s while armed. F1, FAR, MAR (point-wise)
and the NAB score (Standard profile) come from `hotfire evaluate` ([evaluation.md](evaluation.md)).

{reference_table}

{fig_signals}

{fig_overview}

{fig_rls_std}

{fig_rls_max}

{fig_ekf_std}

{fig_ekf_max}

### How this compares with the paper, and why

- **Parameter identification (RLS) sees the leak; the Kalman filter does not.** That is the paper's
  main conclusion (section 9) and it holds here. The leak lowers c_hat of Eq. (5) by about 0.44 %
  (the measured q drops by 0.08 % while P2 drops by 7.4 kPa, [simulator.md](simulator.md)), several
  standard deviations of c_hat's noise, while the Kalman residual is dominated by the inputs' noise
  carried through the model (1-2 kPa at 1 kHz, growing with the sensor noise, mostly the flow
  meter's), and the filter, which must follow the thermal drift of d = b c, absorbs the leak's
  7 kPa drop of P2 into its estimate of d within about a second (the mean residual is back to zero
  by 38 s): "the level of fluctuations with respect to the sensor noise is too low".
- **Which RLS event is flagged differs.** The paper's t_det 3 run flags event 2 and only approaches
  event 1; ours flags the onset (event 1) or alarms during the leak, depending on the setting. Our
  leak closes over 0.2 s and opens over 1 s, and the std method's delta (alpha = 0.97 is a 33 ms
  filter at 1 kHz) inflates within a few tens of samples when the residual's spread grows, so
  whether a change is flagged depends on how fast it is compared with that filter, not only on its
  size. Mascotte's event shapes are not known to us beyond the paper's figures.
- **t_det = 4** catches less than t_det = 3 here, as a larger delta must; the paper reports that it
  caught events 1 and 2. We read that as a property of its data (its fluctuations being larger than
  ours relative to the noise), not of the method.
- **The maximum method** (Eq. 10-11) puts delta at or above the largest recent |r|, so it flags only
  changes faster than alpha's filter (design.md). With theta = 10 the window is 10 ms and delta
  follows |r| closely: the fluctuations of the leak then give short alarms, as the paper's Fig. 9.
- **The Kalman filter with t_det = 1** raises hundreds of short alarms all run long: a CUSUM with
  delta = 1 sigma and lambda = 2 on a nearly white residual crosses 2 sigma every few hundred
  samples. The paper saw false alarms at 30 s and 50 s "in relation to noise increase"; on a 60 s
  plot at 1 kHz our hundreds of 1-10 ms alarms look the same. This is the configuration's nature,
  not a fault of the run.
- **The baselines.** Redlines at +-5 % never fire (the leak moves P2 by 0.15 %): the paper's
  premise. The fixed-delta CUSUM on p_out, tuned on fault-free runs (delta = 3 sigma of its
  residual), sees the 7 kPa drop of P2 directly and is the fastest detector of the onset among those
  without false alarms here; its price is that delta is in Pa and has to be re-set for every
  operating point (grid below).

## 2. Fault-free behaviour, and how the unstated parameters were chosen

All choices below were made on **fault-free runs only** (`--leak_fraction 0`), with their own
seeds ({tuning_seeds}, at {setpoints} bar: {tuning_runs} runs, {tuning_minutes} min armed), never by
looking at detection results on a leak. Cells are false alarms per hour (and the flagged share of the
armed time).

### RLS: forgetting factor f and reference window N

The residual is r = c_hat - mean of c_hat over the preceding N samples. Two constraints:

1. **c_hat must be close to white.** The CUSUM adds r - delta sample by sample, and delta is t_det
   times r's spread over theta = 500 samples. If c_hat is smoothed over a memory of 1/(1 - f)
   samples, r is correlated over that memory, its excursions above delta last that long, and the
   sums climb on noise alone. The CUSUM is the integrator; the estimator should not integrate too.
2. **The drift must stay below delta.** The heat soak makes c grow by about 2.2 % over the run,
   fastest just after ignition (about 0.13 %/s at arming, time constant 15 s). The mean of the
   preceding N samples lags c_hat by N/2 samples (and c_hat lags c by its memory), so r carries a
   bias of about drift rate x (N/2 + memory) / 1000 Hz, while its spread stays that of the noise.
   With a slow f the noise is averaged away, delta is tiny and the bias dominates: **S1 grows without
   end** (the trap, figure below: the engine's defaults f = 0.999, N = 1000 flag the whole run).

Each cell: false alarms per hour of `rls_std_tdet3 / rls_std_tdet4 / rls_max_lambda7 /
rls_max_theta10` with that f and N (all else as configured), and in parentheses the share of the
armed time `rls_std_tdet3` spent flagged: one alarm that never ends is one false alarm, so the rate
alone hides the trap.

{rls_table}

Chosen: **f = {f}** (memory {memory:.3g} samples) and **N = {n}** samples: the slowest forgetting and
the longest reference that keep all four RLS configurations free of false alarms on every fault-free
run, at every set-point. N = {n} is also theta, the paper's "latest time interval".

{fig_trap}

{fig_chosen}

### EKF: d's random walk and its initial value

b = a^2/V = {b} 1/(m s) (a = 1480 m/s, V = 1 L). The input noises are the simulator's sensor noise
at mid-run, as a bench engineer would set them from data sheets; see parameters.md. d = b c drifts
with the water temperature (c by +2.2 %, b by about +5 % through the speed of sound), up to about
5e-6 of d per sample just after ignition, so the filter needs a random walk on d at least that fast.
The walk is relative to the initial d, and with `initial_d = 0` the filter takes d0 from its first
valid sample, which is **at rest** (before the start-up P1 - P2 and q are sensor noise): d0 is then
arbitrary (on the fault-free run below it is {d0_auto}, {d0_ratio} times smaller than b c0) and so is
the walk. Hence d0 = {d0} = b c0,
with c0 the circuit's cold coefficient. Cells: false alarms per hour of `ekf_std_tdet3`.

{ekf_table}

Chosen: a walk of **{walk}** per sample (twice the fastest thermal drift) with the configured d0.

### The chosen settings on a fault-free run (60 bar)

r and delta in the residual's unit (c for RLS, Pa for EKF); NIS = innovation^2 / S, 1 when the
filter's noise model matches (it is below 1 early and above 1 late because the sensor noise grows
threefold over the run, and the noise settings are mid-run values). Flagged time: {flagged}.

{detail_table}

## 3. Grid: leak amplitude x operating point

Leaks of {leaks} of the flow, at set-points {setpoints} bar (`--setpoint_bar`), seeds
{grid_seeds} ({grid_n} per cell), plus fault-free runs at each set-point with the same seeds:
{grid_runs} runs, `hotfire detect --outputs none`, scored by `hotfire evaluate`. Probability
of detection (POD) = detected leaks / leaks (an alarm starting inside [onset, end + 1 s], or open at
the onset); mean delay over the detected ones; false alarms per hour over the fault-free runs.

**The paper's configurations are the same files at every set-point.** The baselines are re-set per
operating point, as a bench does: redline limits scale with their channel's nominal value, and the
fixed delta is 3 sigma of its residual on a fault-free run at that point, as it was chosen at 60 bar
(the feed ripple the residual rides on grows with the pressure).
Nominal values are the mean over 10-50 s of a fault-free run at that set-point (seed {nominal_seed}),
the "previous firing" a test plan takes them from. `p_out_cusum_60bar` keeps the 60 bar fixed delta
at every set-point, to show what an un-retuned fixed threshold does.

| set-point (bar) | nominal p_in (bar) | nominal p_out (bar) | nominal q (kg/s) | p_out redline (bar) | fixed delta (Pa) |
|---|---|---|---|---|---|
{nominal_rows}

Pooled over the set-points:

{overall}

Per set-point, leak 1 % of the flow:

{per_setpoint}

{fig_curves}

Curves: lambda = {lambdas} for each family (delta settings as in the paper's configuration named in
the legend's family); x is the false-alarm rate on the fault-free runs, y pooled over all set-points.

### Reading the grid

- **One setting at every operating point.** The paper's eight configurations, unchanged, have the
  same false-alarm rate at 40, 60 and 80 bar. This is partly by construction of the study: runs at
  different set-points with the same seed share their noise sequences, and the residuals of the
  adaptive thresholds are scale-free, so the same few alarms recur at the same instants (the
  set-points are not independent samples; the seeds are). Detection holds too: `rls_std_tdet3`
  detects every 1 % leak at every set-point with no false alarm. Detection is somewhat weaker at
  40 bar for the others: the flow is smaller there and the flow meter's noise, which is absolute,
  weighs more. That is the paper's claim (sections 1 and 10), and it holds here.
- **The best of the paper's settings** on our analogue is `rls_std_tdet3` (parameter
  identification, std threshold, t_det 3): no false alarm in the whole study, a 0.5 % leak found
  most of the time within a second. `rls_max_theta10` finds smaller leaks but pays with false
  alarms; the max method with theta = 500 (`rls_max_lambda7`, `ekf_max_theta500`) is the least
  sensitive, as design.md predicts (delta sits above the largest recent |r|).
- **The Kalman configurations** detect leaks from about 1 % of the flow on, later and less often
  than the RLS, except `ekf_std_tdet1`, which "detects" everything because it alarms all the time.
- **The fixed-delta CUSUM** on p_out is the most sensitive detector of these leaks, once re-set for
  each operating point; even re-set by the same 3 sigma rule its false-alarm rate changes with the
  set-point (its residual mixes feed ripple, which scales with pressure, sensor noise, which does
  not, and the heat-soak rise of P2 just after arming, which is larger at 40 bar where the same heat
  warms less water). Not re-set (`p_out_cusum_60bar`) it alarms far more often at 80 bar.
- **Redlines** at +-5 % see none of these leaks: a 2 % leak moves P2 by about 0.6 %.

## Differences from the paper, in one place

- **Data.** Simulated (our simulator, [simulator.md](simulator.md)), not Mascotte firings; one
  reference realisation (seed 1) plus the grid's seeds. The leak and its 1-8 Hz fluctuations, the
  noise growth (x3 over the run) and the heat-soak drift of c and b are our modelling choices.
- **Drift and reference window.** The paper does not say over which interval c_hat's mean is taken
  nor the RLS forgetting; with our drift these decide whether the RLS detector works at all (section
  2). We use N = theta = {n} and f = {f}.
- **The stop transient** is disarmed by the arming schedule, so it is neither detected nor a false
  alarm; the paper counted its detection for some settings.
- **Arming** starts at {armed_from:g} s (end of the start-up label), when the heat soak is at its
  fastest; a bench that arms later would see less drift.
"""


# ---------------------------------------------------------------------------------------------

def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--hotfire", default=os.path.join(REPO, "build", "clients", "cli", "hotfire"),
                        help="the hotfire program (default build/clients/cli/hotfire)")
    parser.add_argument("--out", default=os.path.join(REPO, "out", "paper"), help="directory for intermediate files")
    parser.add_argument("--doc", default=os.path.join(REPO, "docs", "paper-reproduction.md"), help="document to write")
    parser.add_argument("--quick", action="store_true", help="fewer seeds (3 in the grid, 2 in the tuning study)")
    parser.add_argument("--jobs", type=int, default=2, help="parallel hotfire processes (default 2)")
    parser.add_argument("--recording_dir", default=REFERENCE_RUN,
                        help="run to detect on: recording.csv and labels.csv (default tests/data/reference_run)")
    parser.add_argument("--reference_only", action="store_true",
                        help="only the reference run: detection table and figures under --out; no tuning "
                             "study, no grid, no document (the demo's mode)")
    args = parser.parse_args(argv)
    args.out = os.path.abspath(args.out)
    os.makedirs(args.out, exist_ok=True)
    start = time.monotonic()
    hotfire = Hotfire(args.hotfire)
    merged, source = load_paper_configs()

    ref = run_reference(hotfire, merged, args.out, os.path.abspath(args.recording_dir))
    print_reference(ref)
    if args.reference_only:
        reference_figures(ref, merged, copy_to_docs=False)
        log(f"figures in {os.path.join(ref['dir'], 'figures')}; done in {time.monotonic() - start:.0f} s")
        return
    shown = reference_figures(ref, merged)
    tuning = tuning_study(hotfire, merged, args.out, TUNING_SEEDS_QUICK if args.quick else TUNING_SEEDS, args.jobs)
    grid = grid_study(hotfire, merged, args.out, GRID_SEEDS_QUICK if args.quick else GRID_SEEDS, args.jobs)
    overall, _ = grid_tables(grid)
    log("grid, pooled over set-points:")
    log(overall)
    write_doc(args.doc, args, merged, source, ref, shown, tuning, grid, time.monotonic() - start)
    log(f"done in {time.monotonic() - start:.0f} s")


if __name__ == "__main__":
    main()
