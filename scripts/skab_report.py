#!/usr/bin/python3
"""Runs Hotfire's detectors on the SKAB valve1 subset and writes docs/skab.md.

Usage (from the repository root, after building):

    /usr/bin/python3 scripts/skab_report.py --hotfire build/clients/cli/hotfire \
        --data ../shared/data/skab --out out/skab --doc docs/skab.md

What it does, in order:
  0. Reruns the tuning grid of t_det and lambda on normal data only (as --sweep) for the document.
  1. Converts each valve1 file's `anomaly` column into a labels CSV (one `fault` label per run of
     anomalous rows, [first row time, last row time]) and its `changepoint` column into zero-length
     labels (SKAB's NAB changepoints), under --out. The data is read where it lies and never copied
     into the repository; everything written goes under --out.
  2. Runs `hotfire detect` with every configuration in configs/skab/ on each valve1 file, and
     `hotfire evaluate` with SKAB's protocol (first 400 rows not scored, NAB window 60 s, JSON),
     once against the anomaly labels (point-wise) and once against the changepoints (NAB).
  3. Adds "OR" detectors: the union of the alarm intervals of a fixed group of detectors of one
     configuration, written as one detector's episodes and scored by `hotfire evaluate` too.
  4. Pools over the 16 files as SKAB's leaderboard does: point-wise counts summed, then F1, FAR,
     MAR from the sums; NAB raw, null and perfect scores summed, then normalised. The CLI reports
     only each file's normalised NAB score; since null = A_FN * W and perfect = A_TP * W for a file
     with W windows, the pooled score 100 (sum raw - sum null) / (sum perfect - sum null) equals
     sum_i(W_i * nab_i) / sum_i(W_i): the window-weighted mean of the per-file scores.
  5. Scores the same configurations on the anomaly-free run (no labels), both as one long run and
     cut into pieces as long as a valve1 file, each scored like a valve1 file, for false alarms.
  6. Recomputes every file's point-wise counts from episodes.csv and the anomaly column, and the
     headline detectors' pooled NAB from a separate implementation, and compares.

--sweep runs, instead of the report, the tuning study on normal data only (the first 400 rows of
each valve1 file and the anomaly-free run): false-alarm figures over a grid of t_det and lambda.
It never reads a valve1 row past the 400th.
"""

import argparse
import csv
import datetime
import json
import math
import os
import subprocess
import sys
import time

SKIP_ROWS = 400          # SKAB: the first 400 rows of every file are training data
NAB_WINDOW_S = 60        # SKAB's changepoint window
MERGE_GAP_NS = 30 * 10**9  # OR detectors: intervals closer than this form one alarm (as the members)
PROFILES = {"Standard": "standard", "LowFP": "low_fp", "LowFN": "low_fn"}  # SKAB's name: hotfire's key
VALVE1_FILES = [f"{k}.csv" for k in range(16)]

# Detector groups whose union is scored as one detector ("OR"), per configuration. Chosen before
# scoring: the hydraulic quantities of Eq. (5) (flow, pressure) and the pump's load (current).
# "quiet": the channels whose own point-wise FAR stayed <= 5 % on both normal sets at the chosen
# t_det and lambda (the tuning study, normal data only); "all": every detector of the configuration.
OR_GROUPS = {
    "calibrated": {
        "or_hydraulic_cal": ["flow_cal", "pressure_cal", "current_cal"],
        "or_quiet_cal": ["accel2_cal", "current_cal", "flow_cal", "pressure_cal", "voltage_cal"],
        "or_all_cal": None,  # None: every detector of the configuration
    },
    "rolling": {
        "or_hydraulic_roll": ["flow_roll", "pressure_roll", "current_roll"],
        "or_quiet_roll": ["accel1_roll", "accel2_roll", "current_roll", "flow_roll", "pressure_roll", "voltage_roll"],
        "or_all_roll": None,
    },
}
HEADLINE = {"calibrated": "or_hydraulic_cal", "rolling": "or_hydraulic_roll", "rls": "rls_c"}
CHOSEN = {"calibrated": (4.0, 2.0), "rolling": (2.0, 2.0), "rls": (4.0, 20.0)}

# SKAB's leaderboard (its README, all 34 files of SKAB v0.9, not this subset).
# Only the figures the data's README quotes; "" where it gives none.
SKAB_OUTLIER_ROWS = [("Conv-AE", "0.78", "13.55", "28.02"), ("MSET", "0.78", "", ""),
                     ("T-squared+Q", "0.76", "", "")]
SKAB_CHANGEPOINT_ROWS = [("MSCRED", "32.42", "16.53", "40.28"), ("Isolation forest", "26.16", "", ""),
                         ("T-squared+Q", "25.35", "", "")]


# ----------------------------------------------------------------------------------------------
# SKAB files


EPOCH = datetime.datetime(1970, 1, 1, tzinfo=datetime.timezone.utc)


def skab_time_ns(text):
    """SKAB's `datetime` (UTC, as ParseRecordingCsv reads it) in ns since the Unix epoch."""
    d = datetime.datetime.fromisoformat(text.strip()).replace(tzinfo=datetime.timezone.utc) - EPOCH
    return (d.days * 86400 + d.seconds) * 10**9 + d.microseconds * 1000


def read_skab(path, max_rows=None):
    """Header line, data lines (text, no line ends), row times (ns), anomaly and changepoint columns
    (lists of bool, None when the file has no labels).

    Reads at most max_rows data lines when given, so the training part can be read alone."""
    with open(path, newline="") as f:
        header = f.readline().rstrip("\r\n")
        lines = []
        for line in f:
            line = line.rstrip("\r\n")
            if not line:
                continue
            lines.append(line)
            if max_rows is not None and len(lines) >= max_rows:
                break
    names = header.split(";")
    times = [skab_time_ns(line.split(";", 1)[0]) for line in lines]
    labels = {}
    for label in ("anomaly", "changepoint"):
        labels[label] = None
        if label in names:
            col = names.index(label)
            labels[label] = [float(line.split(";")[col]) > 0.5 for line in lines]
    return header, lines, times, labels["anomaly"], labels["changepoint"]


def anomaly_segments(times, anomaly):
    """[(start_ns, end_ns)] of the runs of anomalous rows, inclusive."""
    segments = []
    start = None
    for i, a in enumerate(anomaly):
        if a and start is None:
            start = i
        if not a and start is not None:
            segments.append((times[start], times[i - 1]))
            start = None
    if start is not None:
        segments.append((times[start], times[-1]))
    return segments


def write_labels(path, segments, name):
    with open(path, "w") as f:
        f.write("start_ns,end_ns,kind,name\n")
        for j, (s, e) in enumerate(segments):
            f.write(f"{s},{e},fault,{name}{j}\n")


def write_subset(path, header, lines):
    with open(path, "w") as f:
        f.write(header + "\n")
        for line in lines:
            f.write(line + "\n")


# ----------------------------------------------------------------------------------------------
# hotfire


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"command failed ({p.returncode}): {' '.join(cmd)}\n{p.stderr}")
    return p.stdout


def detect(hotfire, recording, config, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    run([hotfire, "detect", f"--recording={recording}", f"--config={config}", f"--out_dir={out_dir}",
         "--outputs=none", "--quiet"])
    return os.path.join(out_dir, "episodes.csv")


def evaluate(hotfire, recording, labels, episodes, detectors, skip_rows=SKIP_ROWS):
    out = run([hotfire, "evaluate", f"--recording={recording}", f"--labels={labels}", f"--episodes={episodes}",
               f"--skip_samples={skip_rows}", f"--nab_window_s={NAB_WINDOW_S}", "--format=json",
               f"--detector={','.join(detectors)}"])
    return {d["detector"]: d for d in json.loads(out)["detectors"]}


def read_episodes(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["start_ns"] = int(r["start_ns"])
        r["end_ns"] = int(r["end_ns"])
    return rows


def union_intervals(intervals, gap_ns):
    merged = []
    for s, e in sorted(intervals):
        if merged and s <= merged[-1][1] + gap_ns:
            merged[-1][1] = max(merged[-1][1], e)
        else:
            merged.append([s, e])
    return merged


def add_or_detectors(episodes_path, groups, all_names):
    """Appends the OR detectors' episodes to episodes.csv (as s1 episodes named 'any')."""
    rows = read_episodes(episodes_path)
    with open(episodes_path, "a") as f:
        for or_name, members in groups.items():
            members = all_names if members is None else members
            spans = [(r["start_ns"], r["end_ns"]) for r in rows if r["detector"] in members]
            for s, e in union_intervals(spans, MERGE_GAP_NS):
                f.write(f"{or_name},s1,any,{s},{e}\n")


def detector_names(config_path):
    with open(config_path) as f:
        return [d["name"] for d in json.load(f)["detectors"]]


# ----------------------------------------------------------------------------------------------
# pooling (SKAB's leaderboard)


def pool(results):
    """results: per-file JSON scores of one detector. Returns the pooled figures."""
    tp = sum(r["pointwise"]["tp"] for r in results)
    fp = sum(r["pointwise"]["fp"] for r in results)
    tn = sum(r["pointwise"]["tn"] for r in results)
    fn = sum(r["pointwise"]["fn"] for r in results)
    f1 = 2 * tp / (2 * tp + fp + fn) if (2 * tp + fp + fn) else 1.0
    far = 100 * fp / (fp + tn) if (fp + tn) else 0.0
    mar = 100 * fn / (fn + tp) if (fn + tp) else 0.0
    windows = sum(r["nab"]["windows"] for r in results)
    nab = {}
    for p, key in PROFILES.items():
        num = sum(r["nab"]["windows"] * r["nab"]["scores"][key] for r in results if r["nab"]["windows"])
        nab[p] = num / windows if windows else float("nan")
    faults = sum(len(r["faults"]) for r in results)
    detected = sum(r["faults_detected"] for r in results)
    delays = [f["delay_s"] for r in results for f in r["faults"] if f["detected"]]
    false_alarms = sum(r["false_alarms"] for r in results)
    fault_free_s = sum(r["fault_free_s"] for r in results)
    return {"tp": tp, "fp": fp, "tn": tn, "fn": fn, "f1": f1, "far": far, "mar": mar, "nab": nab,
            "windows": windows, "faults": faults, "detected": detected,
            "mean_delay_s": sum(delays) / len(delays) if delays else float("nan"),
            "false_alarms": false_alarms,
            "false_alarms_per_hour": 3600 * false_alarms / fault_free_s if fault_free_s else float("nan"),
            "nab_tp": sum(r["nab"]["true_positives"] for r in results),
            "nab_fp": sum(r["nab"]["false_positives"] for r in results),
            "nab_fn": sum(r["nab"]["false_negatives"] for r in results)}


# ----------------------------------------------------------------------------------------------
# normal data: the anomaly-free run (whole and in pieces) and the valve1 training parts


def normal_runs(data, out):
    """Normal-data runs as (name, recording, labels, skip_rows).

    "pieces": the anomaly-free run cut into pieces as long as a typical valve1 file (1145 rows),
    each scored as a valve1 file is (its first 400 rows not scored). "whole": the anomaly-free run
    as one recording, scored from its row 400. "train": the first 400 rows of each valve1 file,
    scored from row 200 (see halve_windows)."""
    d = os.path.join(out, "normal")
    os.makedirs(d, exist_ok=True)
    no_labels = os.path.join(d, "no_labels.csv")
    write_labels(no_labels, [], "none")
    af_path = os.path.join(data, "anomaly-free", "anomaly-free.csv")
    header, lines, _, _, _ = read_skab(af_path)
    piece = 1145
    pieces = []
    for k in range(len(lines) // piece):
        path = os.path.join(d, f"anomaly_free_piece{k}.csv")
        write_subset(path, header, lines[k * piece:(k + 1) * piece])
        pieces.append((f"piece{k}", path, no_labels, SKIP_ROWS))
    train = []
    for fn in VALVE1_FILES:
        header, lines, _, _, _ = read_skab(os.path.join(data, "valve1", fn), max_rows=SKIP_ROWS)
        assert len(lines) == SKIP_ROWS
        path = os.path.join(d, "valve1_train_" + fn)
        write_subset(path, header, lines)
        train.append((fn[:-4], path, no_labels, SKIP_ROWS // 2))
    return {"pieces": pieces, "whole": [("whole", af_path, no_labels, SKIP_ROWS)], "train": train}


def halve_windows(config, out_path):
    """The configuration with its calibration windows halved, so that it is calibrated on rows
    0-199 of a training part and can be checked for false alarms on rows 200-399. A
    configuration with rolling references is returned as it is (it needs no calibration)."""
    with open(config) as f:
        cfg = json.load(f)
    changed = False
    for d in cfg["detectors"]:
        res = d.get("signal") or d.get("rls")
        if res["reference"]["kind"] == "REFERENCE_KIND_CALIBRATION_MEAN":
            res["reference"]["window"]["samples"] //= 2
            d["delta"]["theta"]["samples"] //= 2
            changed = True
    if not changed:
        return config
    with open(out_path, "w") as f:
        json.dump(cfg, f)
    return out_path


def with_params(config, out_path, t_det, lam):
    with open(config) as f:
        cfg = json.load(f)
    for d in cfg["detectors"]:
        d["delta"]["t_det"] = t_det
        d["cusum"]["threshold_factor"] = lam
    with open(out_path, "w") as f:
        json.dump(cfg, f)
    return out_path


def score_runs(hotfire, config, names, runs, work, groups):
    """Per detector (OR detectors included): the list of per-run JSON scores."""
    results = {n: [] for n in names + list(groups)}
    for name, recording, labels, skip in runs:
        episodes = detect(hotfire, recording, config, os.path.join(work, name))
        add_or_detectors(episodes, groups, names)
        scores = evaluate(hotfire, recording, labels, episodes, list(results), skip_rows=skip)
        for n in results:
            results[n].append(scores[n])
    return results


def score_normal(hotfire, config, cfg_name, normal, work):
    """Pooled false-alarm figures per detector on each normal set."""
    names = detector_names(config)
    groups = OR_GROUPS.get(cfg_name, {})
    out = {}
    for set_name, runs in normal.items():
        c = halve_windows(config, os.path.join(work, "half.json")) if set_name == "train" else config
        res = score_runs(hotfire, c, names, runs, os.path.join(work, set_name), groups)
        out[set_name] = {n: pool(r) for n, r in res.items()}
    return out


def sweep_data(args, normal, configs):
    """{cfg_name: {(t_det, lambda): score_normal(...) without "whole"}} over the grid."""
    table = {}
    sets = {k: v for k, v in normal.items() if k != "whole"}
    for cfg_name in configs:
        config = os.path.join(args.config_dir, cfg_name + ".json")
        table[cfg_name] = {}
        for t_det in args.t_det:
            for lam in args.lam:
                work = os.path.join(args.out, "sweep", f"{cfg_name}_t{t_det:g}_l{lam:g}")
                os.makedirs(work, exist_ok=True)
                c = with_params(config, os.path.join(work, "config.json"), t_det, lam)
                table[cfg_name][(t_det, lam)] = score_normal(args.hotfire, c, cfg_name, sets, work)
    return table


def sweep(args):
    normal = normal_runs(args.data, args.out)
    table = sweep_data(args, normal, args.configs)
    for cfg_name, grid in table.items():
        print(f"== {cfg_name}: FAR % / false alarms per hour, anomaly-free pieces | valve1 rows 200-399")
        for (t_det, lam), sets in grid.items():
            cells = "  ".join(f"{n}:{sets['pieces'][n]['far']:.1f}/{sets['pieces'][n]['false_alarms_per_hour']:.1f}|"
                              f"{sets['train'][n]['far']:.1f}/{sets['train'][n]['false_alarms_per_hour']:.1f}"
                              for n in sets["pieces"])
            print(f"t_det={t_det:g} lambda={lam:g}: {cells}", flush=True)


# ----------------------------------------------------------------------------------------------
# the scored valve1 runs


def prepare_valve1(data, out):
    """Per valve1 file: (name, recording, anomaly labels, changepoint labels, row times, anomaly).

    The anomaly labels are the runs of anomalous rows (point-wise truth; their two edges are
    Hotfire's default NAB changepoints). The changepoint labels hold one zero-length fault label
    per row marked in SKAB's `changepoint` column, so that `hotfire evaluate` scores NAB on exactly
    the changepoints SKAB's leaderboard uses (their point-wise figures are not used)."""
    d = os.path.join(out, "labels")
    os.makedirs(d, exist_ok=True)
    files = []
    for fn in VALVE1_FILES:
        path = os.path.join(data, "valve1", fn)
        _, _, times, anomaly, changepoint = read_skab(path)
        name = "valve1_" + fn[:-4]
        labels = os.path.join(d, name + "_anomaly.csv")
        write_labels(labels, anomaly_segments(times, anomaly), name)
        cps = os.path.join(d, name + "_changepoints.csv")
        write_labels(cps, [(t, t) for t, c in zip(times, changepoint) if c], name + "_cp")
        files.append((name, path, labels, cps, times, anomaly))
    return files


def score_valve1(hotfire, config, cfg_name, files, work):
    """Per detector: (per-file scores against the anomaly labels, against the changepoints)."""
    names = detector_names(config)
    groups = OR_GROUPS.get(cfg_name, {})
    res = {n: ([], []) for n in names + list(groups)}
    for name, recording, labels, cps, _, _ in files:
        episodes = detect(hotfire, recording, config, os.path.join(work, name))
        add_or_detectors(episodes, groups, names)
        by_label = evaluate(hotfire, recording, labels, episodes, list(res))
        by_cp = evaluate(hotfire, recording, cps, episodes, list(res))
        for n in res:
            res[n][0].append(by_label[n])
            res[n][1].append(by_cp[n])
    return res


NAB_WEIGHTS = {"Standard": (1.0, -0.11, -1.0), "LowFP": (1.0, -0.22, -1.0), "LowFN": (1.0, -0.11, -2.0)}


def nab_by_hand(changepoints, detections, window_ns, weights):
    """(raw, null, perfect) of SKAB's NAB, written from its definition (docs/evaluation.md):
    windows [c, c + w] to the right of each changepoint, a window reaching into the next one
    trimming it to start at its end (the shared instant is the earlier window's), the first
    detection in a window scoring A(p) on SKAB's tanh curve, detections in no window A_FP."""
    a_tp, a_fp, a_fn = weights
    windows = []
    for c in sorted(set(changepoints)):
        start = c if not windows or windows[-1][1] < c else windows[-1][1]
        windows.append([start, c + window_ns])
    raw = 0.0
    used = set()
    for k, (s, e) in enumerate(windows):
        inside = [t for t in detections if (s < t if k and windows[k - 1][1] == s else s <= t) and t <= e]
        used.update(inside)
        if inside:
            pos = (min(inside) - s) / (e - s)
            j = min(math.floor(1000 * pos), 999)
            x = -math.pi / 2 + j * math.pi / 999
            raw += (a_tp - a_fp) / 2 * (1 - math.tanh(x) / math.tanh(math.pi / 2)) + a_fp
        else:
            raw += a_fn
    raw += a_fp * sum(1 for t in detections if t not in used)
    return raw, a_fn * len(windows), a_tp * len(windows)


def hand_check(files, work, per_file, headline):
    """Recomputes, independently of hotfire evaluate, every detector's point-wise counts on every file
    (from episodes.csv and the anomaly column) and the headline detector's pooled NAB scores on
    SKAB's changepoints (summing raw, null and perfect). Returns a dict of what was checked."""
    out = {"pairs": 0, "mismatches": [], "example": None, "nab": {}}
    nab_sums = {p: [0.0, 0.0, 0.0] for p in NAB_WEIGHTS}
    for k, (name, _, _, cps, times, anomaly) in enumerate(files):
        episodes = read_episodes(os.path.join(work, name, "episodes.csv"))
        scored_from = times[SKIP_ROWS]
        for det, (by_label, _) in per_file.items():
            spans = [(e["start_ns"], e["end_ns"]) for e in episodes if e["detector"] == det]
            counts = {"tp": 0, "fp": 0, "tn": 0, "fn": 0}
            for i in range(SKIP_ROWS, len(times)):
                predicted = any(s <= times[i] <= e for s, e in spans)
                key = ("t" if predicted == anomaly[i] else "f") + ("p" if predicted else "n")
                counts[key] += 1
            cli = {c: by_label[k]["pointwise"][c] for c in counts}
            out["pairs"] += 1
            if cli != counts:
                out["mismatches"].append((name, det, counts, cli))
            if out["example"] is None and det == headline and counts["tp"] > 0:
                tp, fp, fn = counts["tp"], counts["fp"], counts["fn"]
                out["example"] = (name, det, len(spans), counts, 2 * tp / (2 * tp + fp + fn),
                                  by_label[k]["pointwise"]["f1"])
        with open(cps) as f:
            changepoints = [int(r["start_ns"]) for r in csv.DictReader(f)]
        changepoints = [c for c in changepoints if c >= scored_from]
        detections = [e["start_ns"] for e in episodes if e["detector"] == headline and e["start_ns"] >= scored_from]
        for p, w in NAB_WEIGHTS.items():
            for j, v in enumerate(nab_by_hand(changepoints, detections, NAB_WINDOW_S * 10**9, w)):
                nab_sums[p][j] += v
    for p, (raw, null, perfect) in nab_sums.items():
        out["nab"][p] = 100 * (raw - null) / (perfect - null)
    return out


# ----------------------------------------------------------------------------------------------
# the document


def f2(x, digits=2):
    return "n/a" if x is None or x != x else f"{x:.{digits}f}"


def rls_training_facts(data):
    """Eq. (5) on the training rows: how often P1 - P2 <= 0 with P2 = ambient (Pressure <= 0 bar
    gauge), and the pressure's quantisation, from the first 400 rows of each valve1 file."""
    total = nonpos = 0
    levels = set()
    for fn in VALVE1_FILES:
        header, lines, _, _, _ = read_skab(os.path.join(data, "valve1", fn), max_rows=SKIP_ROWS)
        col = header.split(";").index("Pressure")
        for line in lines:
            p = float(line.split(";")[col])
            levels.add(p)
            total += 1
            nonpos += p <= 0
    return nonpos, total, sorted(levels)


def write_doc(path, ctx):
    L = []
    a = L.append
    a("# Hotfire on SKAB (valve1): real water-loop data")
    a("")
    a("*Generated by `scripts/skab_report.py`; do not edit by hand. Numbers below come from one run "
      f"of that script ({ctx['runtime_s']:.0f} s on the development machine).*")
    a("")
    a("## What was scored")
    a("")
    a("- **Data:** the valve1 part of SKAB v0.9 (16 experiments, `valve1/0.csv` ... `15.csv`, each with "
      "one labelled anomaly: a valve closed in the loop) and its `anomaly-free/anomaly-free.csv` run "
      "(9,405 rows), read in place from `../shared/data/skab` (never copied into the repository). "
      "The rest of SKAB is kept for an independent evaluation and was not used.")
    a("- **Protocol (SKAB's):** the first 400 rows of every file are training data and are not scored. "
      "Outlier problem, point by point over the scored rows: F1, FAR % = FP/(FP+TN), "
      "MAR % = FN/(FN+TP), where a row is predicted anomalous when it lies inside one of the "
      "detector's alarm episodes (both directions, `[first flagged, last flagged]`). Changepoint problem: "
      "NAB with 60 s windows to the right of each changepoint of SKAB's `changepoint` column "
      "(profiles Standard, LowFP, LowFN); a detection is the start of an episode.")
    a("- **Pooling (SKAB's):** point-wise counts summed over the 16 files, then the ratios; NAB raw, null "
      "and perfect scores summed, then normalised. `hotfire evaluate` scores one recording and its JSON "
      "gives each file's normalised NAB score only, so the script pools as "
      "`NAB = sum_i(W_i * NAB_i) / sum_i(W_i)` (W_i: the file's number of windows), which equals "
      "`100 (sum raw - sum null) / (sum perfect - sum null)` because null = A_FN W and perfect = A_TP W.")
    a("- **Tuning:** only on normal data: the first 400 rows of each valve1 file and the anomaly-free run. "
      "The configurations in `configs/skab/` were chosen and committed before the scored part was run "
      "once (section *Choices*). Nothing was changed after scoring.")
    a("")
    a("## Reading SKAB's files")
    a("")
    a("`hotfire detect` reads the SKAB files as they are: `;` separator, mixed CRLF/LF, `datetime` "
      "first (ns since the epoch, UTC), and the channel name `Volume Flow RateRMS` with its spaces is "
      "accepted both in the CSV header and in the configuration. The `anomaly` and `changepoint` "
      "columns are read as extra channels that no detector uses. Labels are converted by the script "
      "into `out/skab/labels/`: one `fault` label per run of `anomaly = 1` rows "
      "(`[first row, last row]`), and, for NAB, one zero-length label per `changepoint = 1` row. "
      f"SKAB marks {ctx['n_changepoints']} changepoints in the 16 files (the anomaly's start, the row after "
      "its end and one or two transitions inside it), where the anomaly edges alone give 32; "
      "the NAB score on the anomaly edges (Hotfire's default) is given as well.")
    a("")
    a("Units: Pressure is `bar` with `gauge: true` (ambient 101325 Pa added), flow `l/min` (converted to "
      "m³/s), temperatures `degC`, current `A`, voltage `V`, vibration `g`. The sample rate is 1 Hz "
      "(`sample_rate_hz: 1`), every window is in samples.")
    a("")
    a("## Choices (made on normal data, before scoring)")
    a("")
    a("Three configurations, each with one detector per channel so that every channel's figures are "
      "visible, and OR detectors (below):")
    a("")
    a("- **`calibrated.json` (`*_cal`): a signal CUSUM against the training part.** r = value − mean of "
      "rows 0-199 (`REFERENCE_KIND_CALIBRATION_MEAN`, 200 samples); δ = t_det × std of r over rows "
      "200-399 (θ = 200, `calibration` 1 sample: δ is frozen from row 400 on, where scoring starts); "
      "Page's CUSUM (`restart_after_detection`) with a 30 s episode merge gap, so that an alarm lasts "
      "as long as the shift does and ends when it ends (without the restart the sums, grown over "
      "minutes of anomaly, would keep the flag up for as long again after it). SKAB's files all start "
      "with normal operation; a valve closure is a step that lasts minutes, and a frozen reference "
      "keeps it visible, where a rolling one forgets it. A δ floor of half a quantisation step "
      "(pressure 16000 Pa, flow 8e-6 m³/s) guards against a flat window.")
    a("- **`rolling.json` (`*_roll`): the paper's scheme.** r = value − mean of the preceding 60 samples, "
      "δ of Eq. (8)-(9) over θ = 60 samples with α = 0.97 (section 7.1), plain two-sided CUSUM of "
      "Eq. (7). It adapts, so it marks the changes (a changepoint detector) rather than the whole "
      "anomalous segment.")
    a("- **`rls.json` (`rls_c`): Eq. (5) as the data README suggests.** RLS estimate of c in "
      "q = c·q^0.125·√(P1 − P2) with P1 = Pressure (gauge + ambient) and P2 = 101325 Pa "
      "(`outlet_pressure` empty), forgetting factor 0.98 (about 50 samples), r = ĉ − mean of ĉ over "
      "its first 120 valid samples, δ from the next 120 valid samples, then frozen; Page's CUSUM as "
      "above. The EKF of Eq. (6) needs a measured outlet pressure, which SKAB does not have, so it "
      "is not run.")
    nonpos, total, levels = ctx["rls_facts"]
    a("")
    a(f"Eq. (5) on SKAB, from the training rows: Pressure takes {len(levels)} values "
      f"({', '.join(f'{v:g}' for v in levels)} bar gauge), i.e. a quantum of about 0.33 bar around a "
      f"mean of about 0.05 bar; P1 − P2 ≤ 0 on {nonpos} of {total} rows ({100 * nonpos / total:.0f} %), "
      "which the estimator counts as invalid input (`negative_pressure_drop`) and skips. The pressure "
      "signal is mostly quantisation noise at this operating point, so ĉ wanders on normal data (its "
      "5-95 % range was about ±8-10 % of its median on `valve1/0`'s training rows and on the first "
      "anomaly-free piece): the model is not established here, and the figures below say how far it gets.")
    a("")
    a("**OR detectors.** An OR of detectors alarms when any member does; its episodes are the union of "
      "the members' episodes, intervals less than 30 s apart merged (the members' own merge gap), and "
      "it is scored like any detector (point-wise on the union; one NAB detection per union interval, "
      "so overlapping member alarms are not counted several times). It is a fair single detector "
      "when its member set is fixed in advance, as here; an OR picked after scoring would not be. "
      "Groups: `or_hydraulic_*` = flow, pressure, current (the quantities of Eq. (5) and the pump's "
      "load: chosen on physics, and the **headline** detector of each family); `or_quiet_*` = the "
      "channels whose own FAR stayed ≤ 5 % on both normal sets at the chosen setting (accel2, current, "
      "flow, pressure, voltage for `_cal`; accel1, accel2, current, flow, pressure, voltage for `_roll`; "
      "the temperatures drift over minutes and fail); `or_all_*` = every channel.")
    a("")
    a("**t_det and λ.** One pair per configuration, the same for all its detectors, from the grid "
      "t_det ∈ {1, 2, 3, 4} × λ ∈ {2, 5, 10, 20}. Rule: the most sensitive pair — smallest "
      "t_det·(1 + λ/10), the persistent shift (in training standard deviations) detected within "
      "10 samples — whose headline detector has FAR ≤ 5 % and ≤ 5 false alarms/h on both normal "
      "sets: (a) the anomaly-free run cut into 8 pieces of 1145 rows, each scored like a valve1 file "
      "(calibrated on its first 400 rows, scored after); (b) rows 200-399 of each valve1 file, with "
      "the `_cal` and RLS calibration windows halved so they end at row 199. Chosen: "
      f"`calibrated` t_det = {CHOSEN['calibrated'][0]:g}, λ = {CHOSEN['calibrated'][1]:g}; "
      f"`rolling` t_det = {CHOSEN['rolling'][0]:g}, λ = {CHOSEN['rolling'][1]:g} (the paper's λ, with a "
      f"lower t_det than its 3); `rls` t_det = {CHOSEN['rls'][0]:g}, λ = {CHOSEN['rls'][1]:g}: no pair met the "
      "target for RLS, this one has the lowest FAR on both sets.")
    a("")
    a("Headline detector on normal data over the grid (FAR % / false alarms per hour; pieces | valve1 "
      "rows 200-399; the chosen pair in bold):")
    a("")
    for cfg_name, grid in ctx["sweep"].items():
        head = HEADLINE[cfg_name]
        lams = sorted({lam for _, lam in grid})
        a(f"`{cfg_name}` (`{head}`):")
        a("")
        a("| t_det \\ λ | " + " | ".join(f"{lam:g}" for lam in lams) + " |")
        a("|---|" + "---|" * len(lams))
        for t_det in sorted({t for t, _ in grid}):
            cells = []
            for lam in lams:
                s = grid[(t_det, lam)]
                c = (f"{s['pieces'][head]['far']:.1f} / {s['pieces'][head]['false_alarms_per_hour']:.1f} | "
                     f"{s['train'][head]['far']:.1f} / {s['train'][head]['false_alarms_per_hour']:.1f}")
                c = c.replace(" | ", " ‖ ")
                cells.append(f"**{c}**" if (t_det, lam) == CHOSEN[cfg_name] else c)
            a(f"| {t_det:g} | " + " | ".join(cells) + " |")
        a("")
    a("## Results on valve1 (16 files, scored rows only; tuned on anomaly-free + first 400 rows)")
    a("")
    a("Pooled as SKAB pools. NAB on SKAB's changepoints. *Faults*: labelled anomalies with an episode "
      "starting inside them (or up to 1 s after) or open at their start; *delay*: mean from the "
      "anomaly's start; *FA*: episodes starting outside every anomaly, pooled per hour of "
      "anomaly-free scored time. Headline detectors in bold.")
    a("")
    a("| detector | F1 | FAR % | MAR % | NAB Standard | NAB LowFP | NAB LowFN | faults | delay s | FA (per h) |")
    a("|---|---|---|---|---|---|---|---|---|---|")
    for cfg_name, dets in ctx["valve1"].items():
        for det, (p_label, p_cp) in dets.items():
            name = f"**{det}**" if det == HEADLINE[cfg_name] else det
            a(f"| {name} | {f2(p_label['f1'])} | {f2(p_label['far'])} | {f2(p_label['mar'])} | "
              f"{f2(p_cp['nab']['Standard'])} | {f2(p_cp['nab']['LowFP'])} | {f2(p_cp['nab']['LowFN'])} | "
              f"{p_label['detected']}/{p_label['faults']} | {f2(p_label['mean_delay_s'], 0)} | "
              f"{p_label['false_alarms']} ({f2(p_label['false_alarms_per_hour'], 1)}) |")
    a("")
    a("NAB with Hotfire's default changepoints (the anomaly's first and last rows, 32 windows), for comparison:")
    a("")
    a("| detector | NAB Standard | NAB LowFP | NAB LowFN |")
    a("|---|---|---|---|")
    for cfg_name, dets in ctx["valve1"].items():
        for det in [HEADLINE[cfg_name]] + [d for d in OR_GROUPS.get(cfg_name, {}) if d != HEADLINE[cfg_name]]:
            p = dets[det][0]["nab"]
            a(f"| {det} | {f2(p['Standard'])} | {f2(p['LowFP'])} | {f2(p['LowFN'])} |")
    a("")
    a("What the numbers say (written after the single scoring run; nothing was tuned on it):")
    a("")
    for item in DISCUSSION:
        a(f"- {item}")
    a("")
    a("### SKAB's leaderboard, for orientation only")
    a("")
    a("These rows are quoted from SKAB's README as the data folder's README reproduces them. They cover "
      "**all 34 files** of SKAB (valve1, valve2, other-faults), not this 16-file valve1 subset, and the "
      "methods were trained on SKAB's own splits: the comparison is indicative only. SKAB has no CUSUM entry.")
    a("")
    a("| method (SKAB, 34 files) | F1 | FAR % | MAR % |")
    a("|---|---|---|---|")
    for r in SKAB_OUTLIER_ROWS:
        a(f"| {r[0]} | {r[1]} | {r[2] or '—'} | {r[3] or '—'} |")
    a("")
    a("| method (SKAB, 34 files) | NAB Standard | NAB LowFP | NAB LowFN |")
    a("|---|---|---|---|")
    for r in SKAB_CHANGEPOINT_ROWS:
        a(f"| {r[0]} | {r[1]} | {r[2] or '—'} | {r[3] or '—'} |")
    a("")
    a("## False alarms on the anomaly-free run")
    a("")
    a("The same configurations on normal data. *Pieces*: the run cut into 8 pieces of 1145 rows, each "
      "scored from its row 400 like a valve1 file. *Whole*: the run (9,405 rows, about 2.6 h) as one "
      "recording scored from row 400, so the `_cal` references, frozen on its first rows, must hold for "
      "2.5 h (SKAB's valve1 files last about 19 min). Note the anomaly-free run is at another operating "
      "point than valve1 (flow about 125 l/min instead of 32, vibration 8 times higher).")
    a("")
    a("| detector | pieces FAR % | pieces FA/h | whole FAR % | whole FA/h | valve1 rows 200-399 FAR % |")
    a("|---|---|---|---|---|---|")
    for cfg_name, sets in ctx["normal"].items():
        for det in sets["pieces"]:
            a(f"| {det} | {f2(sets['pieces'][det]['far'], 1)} | {f2(sets['pieces'][det]['false_alarms_per_hour'], 1)} | "
              f"{f2(sets['whole'][det]['far'], 1)} | {f2(sets['whole'][det]['false_alarms_per_hour'], 1)} | "
              f"{f2(sets['train'][det]['far'], 1)} |")
    a("")
    a("## Checks")
    a("")
    checks = ctx["hand_check"]
    pairs = sum(h["pairs"] for h in checks.values())
    mism = sum(len(h["mismatches"]) for h in checks.values())
    a(f"- Point-wise counts recomputed by the script from each `episodes.csv` and the `anomaly` column, "
      f"independently of `hotfire evaluate`, for every detector on every file: {pairs} detector-file "
      f"pairs, {mism} mismatches.")
    for cfg_name, h in checks.items():
        if h["example"]:
            name, det, n_ep, c, f1_hand, f1_cli = h["example"]
            a(f"- Example, `{det}` on `{name}` (the first file where it has a true positive): {n_ep} "
              f"episode(s); TP {c['tp']}, FP {c['fp']}, TN {c['tn']}, FN {c['fn']}; F1 = 2·{c['tp']} / "
              f"(2·{c['tp']} + {c['fp']} + {c['fn']}) = {f1_hand:.4f} (hotfire evaluate: {f1_cli:.4f}).")
    a("- NAB of each headline detector recomputed from its episode starts and SKAB's changepoints by a "
      "separate implementation in the script (`nab_by_hand`: raw, null and perfect summed over the files, "
      "then normalised), against the pooled `hotfire evaluate` figures (Standard / LowFP / LowFN):")
    for cfg_name, h in checks.items():
        cli = ctx["valve1"][cfg_name][HEADLINE[cfg_name]][1]["nab"]
        a(f"  - `{HEADLINE[cfg_name]}` by hand " + " / ".join(f"{h['nab'][p]:.2f}" for p in NAB_WEIGHTS)
          + ", hotfire " + " / ".join(f"{cli[p]:.2f}" for p in NAB_WEIGHTS) + ".")
    a("- The pooled point-wise ratios come from the summed counts, not from per-file ratios.")
    a("")
    a("## Findings about the tools")
    a("")
    for item in ctx["findings"]:
        a(f"- {item}")
    a("")
    a("## Reproduce")
    a("")
    a("    cmake -S . -B build -G Ninja && cmake --build build -j2")
    a("    /usr/bin/python3 scripts/skab_report.py --hotfire build/clients/cli/hotfire \\")
    a("        --data ../shared/data/skab --out out/skab --doc docs/skab.md")
    a("")
    a("`--sweep` prints the tuning grid on normal data only (all detectors), without scoring valve1.")
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")


DISCUSSION = [
    "The flow channel carries the detection. Current and pressure raised no alarm on any valve1 file "
    "at the chosen settings (in either family), so each `or_hydraulic_*` equals its flow detector. "
    "Pressure is quantised at 0.33 bar with a standard deviation of about 0.26 bar on normal rows: a "
    "closure that changes it by less than a quantum or two is invisible to it.",
    "`calibrated` (frozen training mean, Page's CUSUM) is the outlier detector: no false-positive row "
    "(FAR 0.00 %), 11 of 16 anomalies found, but about half the anomalous rows missed (MAR 48 %), so "
    "F1 0.69, below the best leaderboard rows (0.76-0.78 on all 34 files).",
    "`rolling` (the paper's adaptive scheme) is the changepoint detector: its alarms are short (MAR 84 %), "
    "but they start at the changes; NAB Standard 29.4 on SKAB's changepoints lies between the "
    "leaderboard's Isolation forest (26.16) and MSCRED (32.42) on all 34 files, and with few false "
    "alarms its LowFP score (28.8) stays close to its Standard one. Indicative only: another subset.",
    "Adding channels costs more than it brings: the temperature channels drift over minutes, alarm in and "
    "out of the anomalies, and turn `or_all_*` into a high-FAR detector (FAR 48 % and 36 %); the "
    "`or_quiet_*` groups, chosen on normal data, add a few false alarms and little detection.",
    "Eq. (5) does not carry over: with the downstream side at ambient, a fifth of the rows have "
    "P1 − P2 ≤ 0 and the rest a pressure drop of a few quanta, so ĉ follows the pressure's quantisation "
    "noise; `rls_c` finds 9 of 16 anomalies late (mean delay about 190 s) with F1 0.24 and NAB 7.8.",
    "On the anomaly-free run the headline detectors keep within the target when they are used as tuned "
    "(pieces of a valve1 file's length: 2.7 % and 3.7 % FAR, under 5 alarms/h). A reference frozen for "
    "2.5 h does not hold: `or_hydraulic_cal` on the whole run flags 82 % of the rows (the flow at "
    "125 l/min wanders away from its first rows' mean over hours), while the rolling family is "
    "unaffected (3.3 %).",
]

FINDINGS = [
    "No blocker: the CSV reader and the configuration accept SKAB's files and the column name "
    "`Volume Flow RateRMS` as they are, so no converted copy is needed.",
    "`hotfire detect --help` and `hotfire evaluate --help` print \"No flags matched.\": Abseil's "
    "`--help` lists only flags defined in a file named after the program, and the CLI's flags live in "
    "`clients/cli/cli_flags.cc`, `detect_command.cc`, `evaluate_command.cc`. Repro: "
    "`build/clients/cli/hotfire detect --help`. Workaround: `--helpfull` (or `--help=cli`). Fixed since: "
    "each command parses its own flags, and `--help` lists them and exits 0 (docs/client.md).",
    "`hotfire detect --outputs=none` reports \"wrote none and <dir>/episodes.csv\" (cosmetic; "
    "`clients/cli/detect_command.cc`), and `--quiet` silences only the progress on stderr, not the "
    "summary table on stdout.",
    "`hotfire evaluate` scores one recording at a time and its JSON gives the normalised NAB score per "
    "profile but not the raw, null and perfect scores, so the CLI cannot pool runs as SKAB does "
    "(`hotfire::eval::AggregateSkab` exists in the library but has no front end). Worked around by "
    "the window-weighted mean above, which is exact.",
    "Hotfire's NAB takes the changepoints from the fault labels' edges (first and last anomalous "
    "row); SKAB's leaderboard takes its `changepoint` column (the first anomalous row, the first row "
    "after the anomaly, and transitions inside it). Worked around with zero-length labels at SKAB's "
    "changepoints; both scores are reported.",
]


def report(args):
    t0 = time.time()
    configs = args.configs
    normal = normal_runs(args.data, args.out)
    ctx = {"sweep": sweep_data(args, normal, configs), "normal": {}, "valve1": {}}
    for cfg_name in configs:
        config = os.path.join(args.config_dir, cfg_name + ".json")
        ctx["normal"][cfg_name] = score_normal(args.hotfire, config, cfg_name, normal,
                                               os.path.join(args.out, "normal", cfg_name))
    files = prepare_valve1(args.data, args.out)
    ctx["n_changepoints"] = sum(
        sum(1 for line in open(cps) if line[0].isdigit()) for _, _, _, cps, _, _ in files)
    ctx["hand_check"] = {}
    for cfg_name in configs:
        config = os.path.join(args.config_dir, cfg_name + ".json")
        work = os.path.join(args.out, "valve1", cfg_name)
        per_file = score_valve1(args.hotfire, config, cfg_name, files, work)
        ctx["valve1"][cfg_name] = {n: (pool(lab), pool(cp)) for n, (lab, cp) in per_file.items()}
        ctx["hand_check"][cfg_name] = hand_check(files, work, per_file, HEADLINE[cfg_name])
    ctx["rls_facts"] = rls_training_facts(args.data)
    ctx["findings"] = FINDINGS
    ctx["runtime_s"] = time.time() - t0
    write_doc(args.doc, ctx)
    for cfg_name, dets in ctx["valve1"].items():
        for det, (p_label, p_cp) in dets.items():
            print(f"{det:20s} F1 {p_label['f1']:.3f} FAR {p_label['far']:6.2f} MAR {p_label['mar']:6.2f} "
                  f"NAB {p_cp['nab']['Standard']:7.2f} {p_cp['nab']['LowFP']:7.2f} {p_cp['nab']['LowFN']:7.2f}")
    for cfg_name, h in ctx["hand_check"].items():
        cli = ctx["valve1"][cfg_name][HEADLINE[cfg_name]][1]["nab"]
        print(f"hand check {cfg_name}: {h['pairs']} pairs, {len(h['mismatches'])} mismatches {h['mismatches'][:2]}; "
              f"NAB by hand {h['nab']} vs pooled CLI {cli}")
    print(f"wrote {args.doc} in {ctx['runtime_s']:.0f} s")


def main():
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hotfire", default=os.path.join(repo, "build", "clients", "cli", "hotfire"))
    ap.add_argument("--data", default=os.path.join(repo, "..", "shared", "data", "skab"))
    ap.add_argument("--out", default=os.path.join(repo, "out", "skab"))
    ap.add_argument("--doc", default=os.path.join(repo, "docs", "skab.md"))
    ap.add_argument("--config_dir", default=os.path.join(repo, "configs", "skab"))
    ap.add_argument("--configs", nargs="+", default=["calibrated", "rolling", "rls"])
    ap.add_argument("--sweep", action="store_true", help="only the tuning grid on normal data (no valve1 scoring)")
    ap.add_argument("--t_det", nargs="+", type=float, default=[1, 2, 3, 4])
    ap.add_argument("--lam", nargs="+", type=float, default=[2, 5, 10, 20])
    args = ap.parse_args()
    if args.sweep:
        sweep(args)
    else:
        report(args)


if __name__ == "__main__":
    main()
