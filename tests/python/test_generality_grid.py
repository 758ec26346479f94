"""Tests of scripts/generality_grid.py: the grid's design rules, the configuration filling, the
PCA peer against closed forms, and one simulated run end to end (when the CLI is built).

Run from the repository root with Debian's python3 (numpy):
    /usr/bin/python3 -m unittest discover -s tests/python -p test_generality_grid.py -v
"""

import json
import os
import sys
import tempfile
import unittest

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "scripts"))

import generality_grid as grid  # noqa: E402

CLI = os.environ.get("HOTFIRE_CLI_PATH", os.path.join(REPO, "build", "clients", "cli", "hotfire"))


class GridDesignTest(unittest.TestCase):
    def setUp(self):
        self.runs = grid.grid_runs()

    def test_tune_seeds_are_disjoint_from_every_scored_seed(self):
        tune = {r["seed"] for r in self.runs if r["role"] == "tune"}
        scored = {r["seed"] for r in self.runs if r["role"] == "score"}
        self.assertTrue(tune)
        self.assertFalse(tune & scored)
        self.assertTrue(all(r["kind"] == "none" for r in self.runs if r["role"] == "tune"))

    def test_each_circuit_has_one_long_fault_free_tune_run_and_held_out_seeds_are_checked(self):
        long_runs = [r for r in self.runs if r["run"].startswith("tune_long")]
        self.assertEqual(sorted(r["circuit"] for r in long_runs), sorted(grid.CIRCUITS))
        self.assertTrue(all(r["duration_s"] == grid.TUNE_LONG_DURATION_S and r["kind"] == "none" for r in long_runs))
        args = grid.simulate_args(long_runs[0])
        self.assertIn("--duration_s=600", args)
        self.assertIn("--stop_s=596", args)  # stopped as long before the end as every run
        self.assertEqual(grid.parse_seeds("11-13,20"), (11, 12, 13, 20))
        with self.assertRaises(SystemExit):
            grid.parse_seeds("1000-1001")  # a tune seed may never be scored
        held_out = grid.grid_runs(grid.parse_seeds("11-20"))
        self.assertFalse({r["seed"] for r in held_out if r["role"] == "score"} & set(grid.SCORE_SEEDS))

    def test_every_circuit_has_every_fault_size_seed_and_setpoint_mode(self):
        self.assertGreaterEqual(len(grid.CIRCUITS), 5)
        for circuit in grid.CIRCUITS:
            for kind, sizes in grid.FAULTS.items():
                for size in sizes:
                    for change in (False, True):
                        seeds = sorted(r["seed"] for r in self.runs if r["circuit"] == circuit
                                       and r["kind"] == kind and r["size"] == size
                                       and r["setpoint_change"] == change)
                        self.assertEqual(seeds, list(grid.SCORE_SEEDS), (circuit, kind, size, change))
            kinds = [r["kind"] for r in self.runs if r["circuit"] == circuit and r["role"] == "score"]
            self.assertEqual(kinds.count("none"), 2 * len(grid.SCORE_SEEDS))
            self.assertEqual(kinds.count("noise_burst"), len(grid.SCORE_SEEDS))

    def test_smallest_leak_is_the_reference_runs_and_names_are_unique(self):
        self.assertEqual(min(grid.FAULTS["leak"]), 0.005)
        names = [(r["circuit"], r["run"]) for r in self.runs]
        self.assertEqual(len(names), len(set(names)))

    def test_setpoint_changes_are_eight_to_twenty_percent_of_the_feed(self):
        for r in self.runs:
            if r["setpoint_change"]:
                feed = grid.CIRCUITS[r["circuit"]]["setpoint_bar"]
                change = abs(r["setpoint_change_bar"] / feed - 1.0)
                self.assertGreaterEqual(change, 0.08 - 1e-9)
                self.assertLessEqual(change, 0.20 + 1e-9)

    def test_simulate_args_carry_the_fault_the_circuit_and_the_change(self):
        run = {"circuit": "large_cavity_low_p", "seed": 3, "kind": "blockage", "size": 0.02,
               "setpoint_change": True, "setpoint_change_bar": 44.0, "noise_burst_channel": None}
        args = grid.simulate_args(run)
        for flag in ("--seed=3", "--fault=blockage", "--fault_size=0.02",
                     "--cavity_volume_m3=0.003", "--setpoint_bar=40",
                     "--setpoint_changes=12:44", "--noise_scale=1.5"):
            self.assertIn(flag, args)


class ScoringHelpersTest(unittest.TestCase):
    def test_fill_config_sets_every_ekf_b_and_the_arming_without_touching_the_base(self):
        base = {"detectors": [{"name": "a", "ekf": {"b": 1.0, "initial_d": 2.0}},
                              {"name": "g", "group": {"members": [{"ekf": {"b": 3.0}}]}},
                              {"name": "r", "rls": {"forgetting_factor": 0.5}}],
                "arming": [{"t_s": 0, "armed": True}]}
        arming = [{"t_s": 0, "armed": False}, {"t_s": 5.5, "armed": True}]
        filled = grid.fill_config(base, 7e8, arming)
        self.assertEqual(filled["detectors"][0]["ekf"], {"b": 7e8, "initial_d": 2.0})
        self.assertEqual(filled["detectors"][1]["group"]["members"][0]["ekf"]["b"], 7e8)
        self.assertEqual(filled["detectors"][2], base["detectors"][2])
        self.assertEqual(filled["arming"], arming)
        self.assertEqual(base["detectors"][0]["ekf"]["b"], 1.0)

    def test_armed_seconds_sums_the_armed_stretches(self):
        arming = [{"t_s": 0, "armed": False}, {"t_s": 5.5, "armed": True},
                  {"t_s": 12, "armed": False}, {"t_s": 15, "armed": True}, {"t_s": 36, "armed": False}]
        self.assertAlmostEqual(grid.armed_seconds(arming, 40.0), 6.5 + 21.0)
        self.assertAlmostEqual(grid.armed_seconds(arming[:2], 40.0), 34.5)


    def test_summarise_counts_open_episode_detections_apart_from_the_delays(self):
        def result(detected, open_episode, delay, f1):
            return {"detected": [detected], "detected_by_open_episode": [open_episode],
                    "delay_s": [delay], "f1": f1}
        summary = grid.summarise([result(True, False, 0.3, 0.9), result(True, False, 0.8, 0.7),
                                  result(True, True, 0.0, 0.5), result(False, False, None, 0.0)])
        self.assertEqual(summary["runs"], 4)
        self.assertEqual(summary["found"], 3)
        self.assertEqual(summary["found_by_open_episode"], 1)
        self.assertEqual(summary["found_after_onset"], 2)
        self.assertEqual(summary["within_0_5_s"], 1)
        self.assertEqual(summary["within_1_s"], 2)
        self.assertAlmostEqual(summary["mean_delay_s"], 0.55)
        self.assertAlmostEqual(summary["mean_f1"], 0.525)


class PcaTest(unittest.TestCase):
    def test_block_means_average_consecutive_blocks(self):
        t = np.arange(45, dtype=np.int64) * 1_000_000
        start, end, x = grid.block_means(t, [np.arange(45.0), 2.0 * np.arange(45.0)], block=20)
        np.testing.assert_array_equal(start, [0, 20_000_000])
        np.testing.assert_array_equal(end, [19_000_000, 39_000_000])
        np.testing.assert_allclose(x, [[9.5, 19.0], [29.5, 59.0]])

    def test_t2_plus_q_over_the_last_eigenvalue_is_the_mahalanobis_distance(self):
        # With one of three components discarded, the residual lies along the discarded
        # eigenvector: Q = t_3^2, and T^2 + Q / l_3 = z' R^-1 z (R the correlation matrix).
        rng = np.random.default_rng(5)
        mixing = np.array([[1.0, 0.0, 0.0], [0.3, 0.9, 0.0], [0.6, 0.6, 0.2]])  # k = 2 at 90 %
        x = rng.standard_normal((4000, 3)) @ mixing.T * [5e3, 4e3, 0.01] + [6e6, 5e6, 3.4]
        monitor = grid.PcaMonitor(x)
        self.assertEqual(monitor.k, 2)
        t2, q = monitor.statistics(x[:50])
        z = (x[:50] - x.mean(axis=0)) / x.std(axis=0, ddof=1)
        r = np.corrcoef(x, rowvar=False)
        mahalanobis = np.einsum("ij,ij->i", z, np.linalg.solve(r, z.T).T)
        last = np.linalg.eigvalsh(r)[0]
        np.testing.assert_allclose(t2 + q / last, mahalanobis, rtol=1e-9)

    def test_limits_flag_a_thousandth_of_the_training_data_per_statistic(self):
        rng = np.random.default_rng(9)
        x = rng.standard_normal((20000, 3)) @ np.array([[1, 0, 0], [0.8, 0.6, 0], [0.5, 0.5, 0.7]]).T
        monitor = grid.PcaMonitor(x)
        t2, q = monitor.statistics(x)
        self.assertEqual(int((t2 > monitor.t2_limit).sum()), 20)
        self.assertEqual(int((q > monitor.q_limit).sum()), 20)

    def test_persistence_and_episodes_on_a_hand_made_flag_sequence(self):
        flags = np.array([0, 1, 1, 1, 0, 1, 0, 1, 1, 1, 1], dtype=bool)
        start = np.arange(11) * 10
        end = start + 9
        self.assertEqual(grid.flagged_episodes(start, end, flags), [(10, 39), (50, 59), (70, 109)])
        kept = grid.persistent(flags, 3)
        self.assertEqual(grid.flagged_episodes(start, end, kept), [(30, 39), (90, 109)])

    def test_armed_mask_keeps_blocks_wholly_inside_armed_time(self):
        start = np.array([0, 5_000_000_000, 5_490_000_000, 5_500_000_000, 36_000_000_000])
        end = start + 19_000_000
        arming = [{"t_s": 0, "armed": False}, {"t_s": 5.5, "armed": True}, {"t_s": 36, "armed": False}]
        np.testing.assert_array_equal(grid.armed_mask(start, end, arming),
                                      [False, False, False, True, False])


@unittest.skipUnless(os.access(CLI, os.X_OK), "needs the hotfire CLI")
class GenerateRunTest(unittest.TestCase):
    def test_a_generated_run_has_the_circuits_b_and_arming_in_its_manifest_entry(self):
        run = next(r for r in grid.grid_runs() if r["circuit"] == "small_cavity_high_p"
                   and r["kind"] == "sensor_drift" and r["setpoint_change"])
        with tempfile.TemporaryDirectory() as out:
            entry = grid.generate_run(CLI, out, run)
            # b = a^2 / V with a ~ 1480-1520 m/s over the run's water temperatures, V = 0.4 l.
            self.assertGreater(entry["b"], 1480.0 ** 2 / 0.4e-3)
            self.assertLess(entry["b"], 1520.0 ** 2 / 0.4e-3)
            self.assertEqual([a["armed"] for a in entry["arming"]], [False, True, False, True, False])
            self.assertEqual([a["t_s"] for a in entry["arming"]], [0, 5.5, 12, 15, 36])
            self.assertEqual(entry["faults"][0]["kind"], "sensor_drift")
            with open(os.path.join(out, entry["dir"], "labels.csv")) as f:
                self.assertIn("20000000000,27000000000,fault,sensor_drift", f.read())


if __name__ == "__main__":
    unittest.main()
