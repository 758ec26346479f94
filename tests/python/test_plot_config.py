"""Tests of scripts/hotfire_config.py and of plot_figures.py --config (what figures take from a run's
configuration: λ, flag meanings, channel units, redline limits).

The unit table is checked against the engine itself: `hotfire detect` runs redlines on channels in
every unit the engine accepts, and each redline's residual (its channel converted to SI by
core/src/units.cc) must equal hotfire_config's conversion of the recorded value, bit for bit; the
list of units must be the one `hotfire config check` names for an unknown unit.
Run with Debian's python3 (numpy, matplotlib); needs HOTFIRE_CLI_PATH (set by ctest).
"""

import json
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPTS = os.path.join(REPO, "scripts")
PYTHON = "/usr/bin/python3"
CLI = os.environ.get("HOTFIRE_CLI_PATH", os.path.join(REPO, "build", "clients", "cli", "hotfire"))
sys.path.insert(0, SCRIPTS)

import hotfire_config  # noqa: E402
import hotfire_csv  # noqa: E402
import plot_figures  # noqa: E402

ENGINE_UNITS = [u for u in hotfire_config.UNITS if u]  # "" is "no conversion", not a listed unit


def config_text(detectors, channels=(("p_in", "bar"), ("p_out", "Pa"), ("q", "kg/s"))):
    return json.dumps({
        "run_id": "t", "sample_rate_hz": 100,
        "channels": [{"name": n, "unit": u} for n, u in channels],
        "detectors": detectors,
    })


class ReadsConfigurationTest(unittest.TestCase):
    def test_threshold_factor_from_the_file_the_old_key_the_default_or_a_derived_one(self):
        settings = hotfire_config.parse_run_config(config_text([
            {"name": "a", "signal": {"channel": "p_out"}, "cusum": {"threshold_factor": 3.5}},
            {"name": "b", "signal": {"channel": "p_out"}, "cusum": {"lambda": 7}},
            {"name": "c", "signal": {"channel": "p_out"}},
            {"name": "d", "signal": {"channel": "p_out"}, "cusum": {"target_false_alarms_per_hour": 0.5,
                                                                   "threshold_factor": 9}},
            {"name": "e", "group": {"members": ["a", "b"]}},
        ]), "run.json")
        got = {n: (d.threshold_factor, d.threshold_source) for n, d in settings.detectors.items()}
        self.assertEqual(got["a"], (3.5, "configuration"))
        self.assertEqual(got["b"], (7.0, "configuration"))
        self.assertEqual(got["c"], (2.0, "default"))
        self.assertIsNone(got["d"][0])  # the engine derives it; 9 is ignored, as the engine ignores it
        self.assertIn("target_false_alarms_per_hour = 0.5", got["d"][1])
        self.assertEqual(got["e"], (None, "a group has no CUSUM"))

    def test_meanings_and_redline_limits_in_si(self):
        settings = hotfire_config.parse_run_config(config_text([
            {"name": "p_in_redline", "redline": {"channel": "p_in", "low": 40, "high": 65.5},
             "s1_meaning": "supply over pressure", "s2_meaning": "supply lost"},
        ]), "run.json")
        d = settings.detectors["p_in_redline"]
        self.assertEqual((d.s1_meaning, d.s2_meaning), ("supply over pressure", "supply lost"))
        # bar -> Pa by hand: 65.5 bar = 6 550 000 Pa, 40 bar = 4 000 000 Pa.
        self.assertEqual(settings.redline_limits_si("p_in_redline"),
                         [("high limit 65.5 bar", 6_550_000.0), ("low limit 40 bar", 4_000_000.0)])

    def test_bad_configurations_name_the_file_and_field(self):
        cases = [
            (config_text([{"name": "a", "signal": {"channel": "p_out"}, "cusum": {"threshold_factor": "auto"}}]),
             "run.json: detectors[0].cusum.threshold_factor is \"auto\""),
            (config_text([{"name": "a"}]), "run.json: detectors[0]: expected exactly one of"),
            (config_text([{"name": "r", "redline": {"channel": "t_in", "high": 1}}]),
             "run.json: detectors[0].redline.channel: no channel 't_in'"),
            (config_text([], channels=(("p", "mbar"),)), "run.json: channels[0].unit: unknown unit 'mbar'"),
            ("{\n  \"run_id\": ,\n}", "run.json:2:13: not JSON"),
        ]
        for text, message in cases:
            with self.assertRaises(hotfire_config.ConfigError) as caught:
                hotfire_config.parse_run_config(text, "run.json")
            self.assertIn(message, str(caught.exception))

    def test_lambda_flag_wins_over_the_configuration(self):
        settings = hotfire_config.parse_run_config(config_text([
            {"name": "a", "signal": {"channel": "p_out"}, "cusum": {"threshold_factor": 3.5}}]), "run.json")
        args = plot_figures.parse_args(["--out_dir", "x", "--outputs", "o.csv"])
        self.assertEqual(plot_figures.cusum_threshold(args, settings, "a"), (3.5, "λ = 3.5 (configuration)"))
        args = plot_figures.parse_args(["--out_dir", "x", "--outputs", "o.csv", "--lambda", "a=5"])
        self.assertEqual(plot_figures.cusum_threshold(args, settings, "a"), (5.0, "λ = 5 (--lambda)"))
        self.assertEqual(plot_figures.flag_label("S2", "flow_coefficient_low", "leak upstream"),
                         "S2: flow_coefficient_low (leak upstream)")
        self.assertEqual(plot_figures.flag_label("S1", "p_out_above_model", ""), "S1: p_out_above_model")


class AgainstTheEngineTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = cls.tmp.name
        # The reference run's outputs, for the figure tests.
        cls.ref_config = os.path.join(REPO, "configs", "reference_run.json")
        cls.ref_out = os.path.join(cls.dir, "ref_out")
        recording = os.path.join(REPO, "tests", "data", "reference_run", "recording.csv")
        result = subprocess.run([CLI, "detect", "--recording", recording, "--config", cls.ref_config, "--out_dir",
                                 cls.ref_out, "--quiet"], capture_output=True, text=True, timeout=300)
        if result.returncode != 0:
            raise AssertionError(f"hotfire detect on the reference run: {result.stderr}")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def write(self, name, text):
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(text)
        return path

    def test_unit_list_is_the_engines(self):
        path = self.write("bad_unit.json", config_text([], channels=(("p", "furlong"),)))
        result = subprocess.run([CLI, "config", "check", path], capture_output=True, text=True, timeout=60)
        self.assertEqual(result.returncode, 1, result.stderr)
        self.assertIn("furlong", result.stderr)
        # "... (accepted: Pa, kPa, ..., V, or empty for none)": the engine's list, in its order.
        accepted = result.stderr.split("(accepted: ", 1)[1].split(", or empty for none)", 1)[0].split(", ")
        self.assertEqual(accepted, ENGINE_UNITS, result.stderr)

    def test_redline_residuals_equal_this_modules_si_conversion(self):
        channels = [(f"c{i}", unit) for i, unit in enumerate(ENGINE_UNITS)]
        detectors = [{"name": f"r{i}", "redline": {"channel": name, "high": 1e30}} for i, (name, _) in
                     enumerate(channels)]
        config = self.write("units.json", config_text(detectors, channels=channels))
        rng = np.random.default_rng(3)
        values = rng.uniform(-50, 500, size=(40, len(channels)))
        lines = ["time_ns," + ",".join(n for n, _ in channels)]
        for row in range(values.shape[0]):
            lines.append(f"{row * 10_000_000}," + ",".join(repr(float(v)) for v in values[row]))
        recording = self.write("units.csv", "\n".join(lines) + "\n")
        out_dir = os.path.join(self.dir, "units_out")
        result = subprocess.run([CLI, "detect", "--recording", recording, "--config", config, "--out_dir", out_dir,
                                 "--quiet"], capture_output=True, text=True, timeout=120)
        self.assertEqual(result.returncode, 0, result.stderr)
        outputs = hotfire_csv.read_outputs(os.path.join(out_dir, "outputs.csv"))
        settings = hotfire_config.read_run_config(config)
        for i, (name, unit) in enumerate(channels):
            expected = settings.channels[name].to_si(values[:, i])
            got = outputs.detector(f"r{i}").residual
            self.assertTrue(np.array_equal(got, expected), f"unit {unit}: engine {got[:3]} vs {expected[:3]}")

    def test_figures_with_config_draw_every_cusum_and_no_redline_cusum(self):
        figures = os.path.join(self.dir, "ref_figures")
        result = subprocess.run([PYTHON, os.path.join(SCRIPTS, "plot_figures.py"), "--outputs",
                                 os.path.join(self.ref_out, "outputs.csv"), "--config", self.ref_config, "--out_dir",
                                 figures], capture_output=True, text=True, timeout=300)
        self.assertEqual(result.returncode, 0, result.stderr)
        settings = hotfire_config.read_run_config(self.ref_config)
        expected = []
        for name, d in settings.detectors.items():
            expected += [f"residual_{name}.png", f"flags_{name}.png"]
            if d.kind in hotfire_config.CUSUM_KINDS:
                expected.append(f"cusum_{name}.png")
        self.assertIn("cusum_rls_c.png", expected)
        self.assertNotIn("cusum_p_out_redline.png", expected)
        self.assertEqual([os.path.basename(p) for p in result.stdout.split()], expected)

    def test_config_of_other_detectors_is_refused(self):
        config = self.write("other.json", config_text([{"name": "zz", "signal": {"channel": "p_out"}}]))
        result = subprocess.run([PYTHON, os.path.join(SCRIPTS, "plot_figures.py"), "--outputs",
                                 os.path.join(self.ref_out, "outputs.csv"), "--config", config, "--out_dir",
                                 os.path.join(self.dir, "other_figures")], capture_output=True, text=True, timeout=120)
        self.assertEqual(result.returncode, 1)
        self.assertIn(f"--config: {config} has no detector 'rls_c'", result.stderr)
        self.assertNotIn("Traceback", result.stderr)


if __name__ == "__main__":
    unittest.main()
