"""Tests of scripts/hotfire_csv.py (the CSV readers) and scripts/plot_figures.py (the figures).

Run from the repository root with Debian's python3:
    /usr/bin/python3 -m unittest discover -s tests/python -v

A synthetic run is written to a temporary directory: a 20 s recording at 200 Hz with a leak,
start-up and stop transients, a NaN stretch; outputs of three detectors whose names hold dots,
with a disarmed stretch, CUSUM sums computed by Eq. (7) and flags raised by S > lambda*delta.
"""

import os
import random
import struct
import subprocess
import sys
import tempfile
import unittest

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPTS = os.path.join(REPO, "scripts")
PLOT = os.path.join(SCRIPTS, "plot_figures.py")
PYTHON = "/usr/bin/python3"  # Debian's, which has numpy and matplotlib
sys.path.insert(0, SCRIPTS)

import hotfire_csv  # noqa: E402
import plot_figures  # noqa: E402

T0_NS = 1_700_000_000_123_456_789  # above 2^53: a float would not hold it exactly
RATE_HZ = 200
DURATION_S = 20
DT_NS = 1_000_000_000 // RATE_HZ
N = RATE_HZ * DURATION_S
LAMBDA = 2.0
DETECTORS = (  # name, flag_s1 name, flag_s2 name
    ("ekf.std", "p_out_below_model", "p_out_above_model"),
    ("rls_max.theta10", "flow_coefficient_high", "flow_coefficient_low"),
    ("redline", "p_out_above_high_limit", "p_out_below_low_limit"),
)
LABELS = (  # start_s, end_s, kind, name
    (0.0, 3.0, "commanded_transient", "start-up"),
    (8.0, 11.0, "fault", "leak"),
    (17.0, 20.0, "commanded_transient", "stop"),
)
NAN_ROWS = range(1000, 1010)  # p_out not finite: the detectors' input_invalid stretch
EXACT_ROW = 700               # where the exact values below are written
SUFFIXES = ("residual", "delta", "s1", "s2", None, None, "state", "input_fault", "estimate", "nis", "covariance",
            "delta_at_floor")


def ns(seconds):
    return T0_NS + int(round(seconds * 1e9))


def fmt(value):
    """Shortest round-trip form, "nan" and "inf" as Hotfire writes them."""
    return repr(float(value))


def make_run(seed=7):
    """The synthetic run as plain Python values (what the CSV files must read back as)."""
    rng = np.random.default_rng(seed)
    t = np.arange(N) / RATE_HZ
    ramp = np.clip(t / 2.0, 0, 1) * np.clip((DURATION_S - t) / 2.5, 0, 1)
    leak = np.where((t >= 8.0) & (t <= 11.0), 0.25e5 * np.sin(np.pi * (t - 8.0) / 3.0), 0.0)
    p_in = 1e5 + 29e5 * ramp + rng.normal(0, 0.05e5, N)
    p_out = 1e5 + 24e5 * ramp - leak + rng.normal(0, 0.05e5, N)
    p_out[list(NAN_ROWS)] = np.nan
    q = 2.2 * ramp + rng.normal(0, 0.01, N)
    t_in = 290 + rng.normal(0, 0.2, N)
    recording = {"p_in": p_in, "p_out": p_out, "q": q, "t_in": t_in}

    outputs = {}
    for d, (name, _, _) in enumerate(DETECTORS):
        state = np.full(N, "monitoring", dtype=object)
        state[t < 0.5] = "warming_up"
        state[(t >= 0.5) & (t < 3.0)] = "disarmed"
        state[(t >= 3.0) & (t < 4.0)] = "calibrating"
        state[t >= 17.0] = "disarmed"
        state[list(NAN_ROWS)] = "input_invalid"
        fault = np.where(state == "input_invalid", "not_finite", "none").astype(object)
        residual = rng.normal(0, 100.0 * (d + 1), N) + leak * (0.05, -0.03, -0.08)[d]
        residual[:20] = 1e5 * (d + 1)  # an estimator's start-up swing
        residual[list(NAN_ROWS)] = np.nan
        delta = np.where(t < 0.5, np.nan, 300.0 * (d + 1) * (1 + 0.5 * t / DURATION_S))
        s1, s2 = np.zeros(N), np.zeros(N)
        f1, f2 = np.zeros(N, dtype=int), np.zeros(N, dtype=int)
        a1 = a2 = 0.0
        for i in range(N):
            if state[i] == "input_invalid":
                s1[i], s2[i] = a1, a2  # held
                continue
            if state[i] != "monitoring":
                a1 = a2 = 0.0
            else:
                # Eq. (7) of the paper; a flag is S > lambda * delta.
                a1 = max(a1 + residual[i] - delta[i], 0.0)
                a2 = max(a2 - residual[i] - delta[i], 0.0)
                f1[i] = a1 > LAMBDA * delta[i]
                f2[i] = a2 > LAMBDA * delta[i]
            s1[i], s2[i] = a1, a2
        estimate = 25e5 + rng.normal(0, 1e3, N)
        nis = rng.chisquare(1, N) if d == 0 else np.full(N, np.nan)
        covariance = np.full(N, 1e-300)
        outputs[name] = dict(residual=residual, delta=delta, s1=s1, s2=s2, flag_s1=f1, flag_s2=f2,
                             state=state, input_fault=fault, estimate=estimate, nis=nis, covariance=covariance)
    # Cells whose exact reading the tests check.
    outputs["ekf.std"]["residual"][EXACT_ROW] = 0.1
    outputs["ekf.std"]["estimate"][EXACT_ROW] = float("inf")
    outputs["ekf.std"]["covariance"][EXACT_ROW] = 5e-324
    recording["q"][EXACT_ROW] = 0.1
    return recording, outputs


def episodes_of(flags, times_ns):
    """(start_ns, end_ns) of the runs of raised flags (no merging)."""
    out = []
    i = 0
    while i < len(flags):
        if flags[i]:
            j = i
            while j + 1 < len(flags) and flags[j + 1]:
                j += 1
            out.append((times_ns[i], times_ns[j]))
            i = j + 1
        else:
            i += 1
    return out


def write_run(directory, recording, outputs):
    times = [T0_NS + i * DT_NS for i in range(N)]
    paths = {k: os.path.join(directory, f"{k}.csv") for k in ("recording", "labels", "outputs", "episodes")}
    with open(paths["recording"], "w") as f:
        f.write("time_ns," + ",".join(recording) + "\n")
        for i in range(N):
            f.write(f"{times[i]}," + ",".join(fmt(recording[c][i]) for c in recording) + "\n")
    with open(paths["labels"], "w") as f:
        f.write("start_ns,end_ns,kind,name\n")
        for start, end, kind, name in LABELS:
            f.write(f"{ns(start)},{ns(end)},{kind},{name}\n")
    header = ["time_ns"]
    for name, flag1, flag2 in DETECTORS:
        header += [f"{name}.{s if s else (flag1 if k == 4 else flag2)}" for k, s in enumerate(SUFFIXES)]
    with open(paths["outputs"], "w") as f:
        f.write(",".join(header) + "\n")
        for i in range(N):
            cells = [str(times[i])]
            for name, _, _ in DETECTORS:
                o = outputs[name]
                cells += [fmt(o["residual"][i]), fmt(o["delta"][i]), fmt(o["s1"][i]), fmt(o["s2"][i]),
                          str(o["flag_s1"][i]), str(o["flag_s2"][i]), o["state"][i], o["input_fault"][i],
                          fmt(o["estimate"][i]), fmt(o["nis"][i]), fmt(o["covariance"][i]),
                          "1" if i == EXACT_ROW else "0"]
            f.write(",".join(cells) + "\n")
    with open(paths["episodes"], "w") as f:
        f.write("detector,direction,flag,start_ns,end_ns\n")
        for name, flag1, flag2 in DETECTORS:
            for direction, flag, key in (("s1", flag1, "flag_s1"), ("s2", flag2, "flag_s2")):
                for start, end in episodes_of(outputs[name][key], times):
                    f.write(f"{name},{direction},{flag},{start},{end}\n")
    return paths


def png_size(path):
    """(width, height) from the IHDR chunk, after checking the PNG signature."""
    with open(path, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise AssertionError(f"{path} is not a PNG")
    return struct.unpack(">II", head[16:24])


def run_plot(*args):
    return subprocess.run([PYTHON, PLOT, *args], capture_output=True, text=True, timeout=300)


class SyntheticRun(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = cls.tmp.name
        cls.recording, cls.outputs = make_run()
        cls.paths = write_run(cls.dir, cls.recording, cls.outputs)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def write(self, name, text):
        path = os.path.join(self.dir, name)
        with open(path, "w", newline="") as f:
            f.write(text)
        return path


class HotfireCsvTest(SyntheticRun):
    def test_reads_recording_times_and_values_exactly(self):
        rec = hotfire_csv.read_recording(self.paths["recording"])
        self.assertEqual(list(rec.channels), ["p_in", "p_out", "q", "t_in"])
        self.assertEqual(rec.time_ns.dtype, np.int64)
        self.assertEqual(int(rec.time_ns[0]), T0_NS)
        self.assertEqual(int(rec.time_ns[-1]), T0_NS + (N - 1) * DT_NS)
        self.assertEqual(rec.channels["q"][EXACT_ROW], 0.1)
        for name, values in self.recording.items():
            np.testing.assert_array_equal(rec.channels[name], values)  # NaN == NaN here
        self.assertTrue(np.isnan(rec.channels["p_out"][NAN_ROWS.start]))

    def test_reads_semicolons_crlf_bom_spaces_empty_lines_and_empty_cells(self):
        path = self.write("dialect.csv", "\ufefftime_ns ; p_in;q\r\n\r\n10; 0.1 ;nan\r\n20;;-inf\r\n")
        rec = hotfire_csv.read_recording(path)
        self.assertEqual(rec.time_ns.tolist(), [10, 20])
        self.assertEqual(rec.channels["p_in"][0], 0.1)
        self.assertTrue(np.isnan(rec.channels["p_in"][1]))  # empty cell
        self.assertTrue(np.isnan(rec.channels["q"][0]))
        self.assertEqual(rec.channels["q"][1], -np.inf)

    def test_converts_time_in_seconds_and_datetimes_to_nanoseconds(self):
        rec = hotfire_csv.read_recording(self.write("seconds.csv", "time_s,p\n0.001,1\n2.5,2\n"))
        self.assertEqual(rec.time_ns.tolist(), [1_000_000, 2_500_000_000])
        rec = hotfire_csv.read_recording(self.write("dates.csv", "datetime,p\n1970-01-01 00:00:01.5,1\n"))
        self.assertEqual(rec.time_ns.tolist(), [1_500_000_000])

    def test_finds_detector_blocks_by_position_when_names_hold_dots(self):
        out = hotfire_csv.read_outputs(self.paths["outputs"])
        self.assertEqual(out.names, [d[0] for d in DETECTORS])
        for (name, flag1, flag2), block in zip(DETECTORS, out.detectors):
            self.assertEqual((block.name, block.flag_s1_name, block.flag_s2_name), (name, flag1, flag2))
        self.assertIs(out.detector("rls_max.theta10"), out.detectors[1])
        with self.assertRaises(KeyError):
            out.detector("rls_max")

    def test_reads_outputs_values_flags_and_states_exactly(self):
        out = hotfire_csv.read_outputs(self.paths["outputs"])
        self.assertEqual(int(out.time_ns[-1]), T0_NS + (N - 1) * DT_NS)
        ekf = out.detector("ekf.std")
        self.assertEqual(ekf.residual[EXACT_ROW], 0.1)
        self.assertEqual(ekf.estimate[EXACT_ROW], np.inf)
        self.assertEqual(ekf.covariance[EXACT_ROW], 5e-324)
        self.assertTrue(ekf.delta_at_floor[EXACT_ROW])
        self.assertFalse(ekf.delta_at_floor[EXACT_ROW + 1])
        self.assertTrue(np.isnan(ekf.residual[NAN_ROWS.start]))
        for name, _, _ in DETECTORS:
            block, want = out.detector(name), self.outputs[name]
            for field in ("residual", "delta", "s1", "s2", "estimate", "nis", "covariance"):
                np.testing.assert_array_equal(getattr(block, field), want[field], err_msg=f"{name}.{field}")
            np.testing.assert_array_equal(block.flag_s1, want["flag_s1"].astype(bool))
            np.testing.assert_array_equal(block.flag_s2, want["flag_s2"].astype(bool))
            self.assertEqual([hotfire_csv.STATES[c] for c in block.state], list(want["state"]))
            self.assertEqual([hotfire_csv.INPUT_FAULTS[c] for c in block.input_fault], list(want["input_fault"]))
        self.assertGreater(int(ekf.flag_s1.sum() + ekf.flag_s2.sum()), 0, "the synthetic run must raise flags")
        disarmed = ekf.state == hotfire_csv.STATES.index("disarmed")
        self.assertEqual(int(disarmed.sum()), sum(1 for s in self.outputs["ekf.std"]["state"] if s == "disarmed"))
        self.assertFalse(ekf.monitoring[disarmed].any())

    def test_reads_labels_and_episodes(self):
        labels = hotfire_csv.read_labels(self.paths["labels"])
        self.assertEqual([(lb.start_ns, lb.end_ns, lb.kind, lb.name) for lb in labels],
                         [(ns(s), ns(e), k, n) for s, e, k, n in LABELS])
        episodes = hotfire_csv.read_episodes(self.paths["episodes"])
        times = [T0_NS + i * DT_NS for i in range(N)]
        want = [(e.start_ns, e.end_ns) for e in episodes if e.detector == "ekf.std" and e.direction == "s1"]
        self.assertEqual(want, episodes_of(self.outputs["ekf.std"]["flag_s1"], times))
        self.assertTrue(all(e.flag == "p_out_below_model" for e in episodes
                            if e.detector == "ekf.std" and e.direction == "s1"))

    def test_rejects_outputs_whose_column_count_is_not_blocks_of_twelve(self):
        header = "time_ns," + ",".join(f"d.{s or 'f'}" for s in SUFFIXES[:11])
        path = self.write("eleven_columns.csv", header + "\n")
        with self.assertRaises(hotfire_csv.CsvFormatError) as ctx:
            hotfire_csv.read_outputs(path)
        self.assertIn(f"{path}:1: expected time_ns then blocks of 12 columns per detector, got 11", str(ctx.exception))

    def test_rejects_a_block_that_does_not_start_with_residual(self):
        cols = ["x.delta"] + [f"x.{s or 'f' + str(k)}" for k, s in enumerate(SUFFIXES[1:])]
        path = self.write("shifted.csv", "time_ns," + ",".join(cols) + "\n")
        with self.assertRaises(hotfire_csv.CsvFormatError) as ctx:
            hotfire_csv.read_outputs(path)
        self.assertIn(f"{path}:1:2: expected '<detector>.residual'", str(ctx.exception))

    def test_rejects_a_column_of_another_detector_inside_a_block(self):
        cols = [f"a.{s or 'f' + str(k)}" for k, s in enumerate(SUFFIXES)]
        cols[3] = "b.s2"
        path = self.write("mixed.csv", "time_ns," + ",".join(cols) + "\n")
        with self.assertRaises(hotfire_csv.CsvFormatError) as ctx:
            hotfire_csv.read_outputs(path)
        self.assertIn(f"{path}:1:5: expected 'a.s2' in detector 'a', got 'b.s2'", str(ctx.exception))

    def outputs_with_row(self, row):
        header = "time_ns," + ",".join(f"d.x.{s or 'f' + str(k)}" for k, s in enumerate(SUFFIXES))
        good = "5,0.5,1,0,0,0,1,monitoring,none,2,nan,3,0"
        return self.write("row.csv", f"{header}\n{good}\n\n{row}\n")

    def test_names_line_and_column_of_a_bad_cell(self):
        cases = (
            ("6,abc,1,0,0,0,1,monitoring,none,2,nan,3,0", ":4:2: 'abc' is not a number"),
            ("6,0.5,1,0,0,2,1,monitoring,none,2,nan,3,0", ":4:6: flag '2' is not 0 or 1"),
            ("6,0.5,1,0,0,0,1,armed,none,2,nan,3,0", ":4:8: 'armed' is not a detector state"),
            ("6,0.5,1,0,0,0,1,monitoring,nan,2,nan,3,0", ":4:9: 'nan' is not an input fault"),
            ("6.5,0.5,1,0,0,0,1,monitoring,none,2,nan,3,0", ":4:1: '6.5' is not an integer number of nanoseconds"),
            ("6,0.5,1,0,0,0,1,monitoring,none,2,nan,3", ":4:13: expected 13 fields as in the header, got 12"),
        )
        for row, message in cases:
            with self.subTest(row=row):
                path = self.outputs_with_row(row)
                with self.assertRaises(hotfire_csv.CsvFormatError) as ctx:
                    hotfire_csv.read_outputs(path)
                self.assertIn(path + message, str(ctx.exception))

    def test_reads_a_good_row_next_to_an_empty_line(self):
        out = hotfire_csv.read_outputs(self.outputs_with_row("6,-0,1,0,0,1,0,input_invalid,not_finite,2,nan,3,1"))
        block = out.detector("d.x")
        self.assertEqual(out.time_ns.tolist(), [5, 6])
        self.assertEqual(block.flag_s1.tolist(), [False, True])  # columns 6 and 7 of each row
        self.assertEqual(block.flag_s2.tolist(), [True, False])
        self.assertEqual([hotfire_csv.STATES[s] for s in block.state], ["monitoring", "input_invalid"])
        self.assertEqual(block.delta_at_floor.tolist(), [False, True])
        self.assertEqual(np.copysign(1.0, block.residual[1]), -1.0)

    def test_rejects_unknown_label_kind_and_reversed_interval(self):
        path = self.write("labels_bad.csv", "start_ns,end_ns,kind,name\n1,2,leak,x\n")
        with self.assertRaisesRegex(hotfire_csv.CsvFormatError, r"labels_bad\.csv:2:3: kind 'leak'"):
            hotfire_csv.read_labels(path)
        path = self.write("labels_rev.csv", "start_ns,end_ns,kind,name\n5,2,fault,x\n")
        with self.assertRaisesRegex(hotfire_csv.CsvFormatError, r"labels_rev\.csv:2:2: end 2 is before start 5"):
            hotfire_csv.read_labels(path)
        path = self.write("episodes_bad.csv", "detector,direction,flag,start_ns,end_ns\nd,up,f,1,2\n")
        with self.assertRaisesRegex(hotfire_csv.CsvFormatError, r"episodes_bad\.csv:2:2: direction 'up'"):
            hotfire_csv.read_episodes(path)

    def test_rejects_recording_without_a_time_column(self):
        path = self.write("no_time.csv", "t,p\n1,2\n")
        with self.assertRaisesRegex(hotfire_csv.CsvFormatError, r"no_time\.csv:1:1: first column must be one of"):
            hotfire_csv.read_recording(path)


class IntervalTest(unittest.TestCase):
    def test_runs_match_a_naive_scan(self):
        for seed in range(20):
            with self.subTest(seed=seed):
                rnd = random.Random(seed)
                mask = [rnd.random() < 0.4 for _ in range(rnd.randint(0, 60))]
                want, i = [], 0
                while i < len(mask):
                    if mask[i]:
                        j = i
                        while j < len(mask) and mask[j]:
                            j += 1
                        want.append((i, j))
                        i = j
                    else:
                        i += 1
                first, end = plot_figures.runs(np.array(mask, dtype=bool))
                self.assertEqual(list(zip(first.tolist(), end.tolist())), want)

    def test_spans_last_until_the_next_sample(self):
        x = np.array([0.0, 0.5, 1.0, 2.0, 4.0])
        got = plot_figures.spans(x, np.array([False, True, True, False, True]))
        self.assertEqual([(float(a), float(b)) for a, b in got], [(0.5, 1.5), (4.0, 0.0)])

    def test_parses_time_windows(self):
        self.assertEqual(plot_figures.parse_time_window("30:60"), (30.0, 60.0))
        self.assertEqual(plot_figures.parse_time_window(":60"), (None, 60.0))
        self.assertEqual(plot_figures.parse_time_window("2.5:"), (2.5, None))
        for bad in ("60:30", "30", "a:b", "1:2:3"):
            with self.subTest(bad=bad), self.assertRaises(Exception):
                plot_figures.parse_time_window(bad)

    def test_parses_lambdas_for_all_or_named_detectors(self):
        self.assertEqual(plot_figures.parse_lambdas("2"), {None: 2.0})
        self.assertEqual(plot_figures.parse_lambdas("ekf.std=2,rls=7"), {"ekf.std": 2.0, "rls": 7.0})
        with self.assertRaises(Exception):
            plot_figures.parse_lambdas("ekf=-1")


class PlotFiguresTest(SyntheticRun):
    def assert_png(self, path):
        self.assertTrue(os.path.isfile(path), path)
        width, height = png_size(path)
        # ~10 inches at 120 dpi; tight layout trims a little; lanes add height.
        self.assertTrue(900 <= width <= 1300, f"{path}: {width} px wide")
        self.assertTrue(400 <= height <= 1500, f"{path}: {height} px high")
        self.assertGreater(os.path.getsize(path), 15_000, f"{path}: too small to hold a plot")

    def test_writes_every_figure_as_a_png_and_prints_its_path(self):
        out_dir = os.path.join(self.dir, "all")
        p = self.paths
        result = run_plot("--recording", p["recording"], "--labels", p["labels"], "--outputs", p["outputs"],
                          "--episodes", p["episodes"], "--out_dir", out_dir, "--summary",
                          "--lambda", f"ekf.std={LAMBDA:g}", "--title", "synthetic")
        self.assertEqual(result.returncode, 0, result.stderr)
        names = ["signals.png"]
        for name, _, _ in DETECTORS:
            names += [f"residual_{name}.png", f"flags_{name}.png", f"cusum_{name}.png"]
        names.append("flags_overview.png")
        self.assertEqual(result.stdout.split(), [os.path.join(out_dir, n) for n in names])
        for name in names:
            self.assert_png(os.path.join(out_dir, name))

    def test_limits_figures_to_the_chosen_detectors_channels_and_window(self):
        out_dir = os.path.join(self.dir, "some")
        p = self.paths
        result = run_plot("--recording", p["recording"], "--outputs", p["outputs"], "--out_dir", out_dir,
                          "--detectors", "rls_max.theta10", "--channels", "p_out,t_in", "--time_window", "5:12")
        self.assertEqual(result.returncode, 0, result.stderr)
        names = ["signals.png", "residual_rls_max.theta10.png", "flags_rls_max.theta10.png"]
        self.assertEqual(sorted(os.listdir(out_dir)), sorted(names))
        for name in names:
            self.assert_png(os.path.join(out_dir, name))

    def test_malformed_outputs_exits_nonzero_with_a_message_naming_the_file(self):
        with open(self.paths["outputs"]) as f:
            header = f.readline().rstrip("\n").split(",")
        path = self.write("malformed_outputs.csv", ",".join(header[:-1]) + "\n")  # 32 columns, not 33
        result = run_plot("--outputs", path, "--out_dir", os.path.join(self.dir, "bad"))
        self.assertNotEqual(result.returncode, 0)
        self.assertIn(f"plot_figures: error: {path}:1: expected time_ns then blocks of 12 columns", result.stderr)
        self.assertNotIn("Traceback", result.stderr)
        self.assertEqual(result.stdout, "")

    def test_unknown_detector_exits_nonzero_listing_the_detectors(self):
        result = run_plot("--outputs", self.paths["outputs"], "--out_dir", os.path.join(self.dir, "unknown"),
                          "--detectors", "ekf")
        self.assertEqual(result.returncode, 1)
        self.assertIn("--detectors: no detector 'ekf'", result.stderr)
        self.assertIn("ekf.std, rls_max.theta10, redline", result.stderr)

    def test_missing_file_and_bad_window_are_errors(self):
        missing = os.path.join(self.dir, "no_such.csv")
        result = run_plot("--recording", missing, "--out_dir", os.path.join(self.dir, "missing"))
        self.assertEqual(result.returncode, 1)
        self.assertIn(missing, result.stderr)
        result = run_plot("--recording", self.paths["recording"], "--out_dir", self.dir, "--time_window", "9:3")
        self.assertEqual(result.returncode, 2)  # argparse's usage error
        self.assertIn("--time_window: end must be after start", result.stderr)


if __name__ == "__main__":
    unittest.main()
