"""The Python client against a real hotfired: the reference run streamed from numpy arrays
gives `hotfire detect`'s outputs bit for bit and its episodes; sessions as context managers;
errors carry the gRPC code; acknowledgements and watching."""

import json
import os
import subprocess
import sys
import tempfile
import unittest

import grpc
import harness
import numpy as np

import hotfire_client as hc
from hotfire_client.outputs import STATE_NAMES


class PythonClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hotfire_pyclient_")
        cls.server = harness.Hotfired(cls.dir)
        cls.writer = hc.Client(cls.server.address, harness.token("mascotte", "writer"))
        cls.t_ns, cls.columns = hc.read_recording(harness.RECORDING)
        cls.header, cls.table, cls.episodes = harness.offline()

    @classmethod
    def tearDownClass(cls):
        cls.writer.close()
        cls.server.stop()

    def test_streamed_reference_run_equals_offline_detect_bit_for_bit(self):
        with self.writer.create_session("py_reference", harness.CONFIG) as session:
            self.assertTrue(session.created)
            result = session.stream(self.t_ns, self.columns, batch_samples=777)
        self.assertEqual(session.state, "closed")
        self.assertEqual(harness.dataframe_mismatches(result.to_dataframe(), self.header, self.table), [])
        # The numpy view holds the same bits as the table.
        rls = result.outputs["rls_c"]
        self.assertTrue(harness.same_bits(rls.residual, self.table["rls_c.residual"]))
        self.assertTrue(np.array_equal(result.outputs.t_ns, self.table["time_ns"]))
        got = [(e.detector, e.direction, e.flag, e.start_ns, e.end_ns) for e in session.summary.episodes]
        self.assertEqual(got, self.episodes)
        self.assertGreater(len(got), 0)
        self.assertEqual(result.stats.attaches, 1)
        self.assertEqual(result.stats.unacked_samples, 0)

    def test_every_detector_kind_streamed_equals_offline_detect_and_carries_its_evidence(self):
        # Held detectors with capped sums and lambda from a target, both multivariate methods, a
        # redline and a 2-of-5 group: the same bits as detect, and DetectorInfo says what a flag means.
        config = os.path.join(harness.SOURCE, "tests", "data", "reference_run", "every_kind.json")
        header, table, episodes = harness.offline(config)
        with self.writer.create_session("py_every_kind", config) as session:
            columns = {name: self.columns[name] for name in session.channels}  # the session's channels only
            result = session.stream(self.t_ns, columns, batch_samples=500)
        self.assertEqual(harness.dataframe_mismatches(result.to_dataframe(), header, table), [])
        got = [(e.detector, e.direction, e.flag, e.start_ns, e.end_ns) for e in session.summary.episodes]
        self.assertEqual(got, episodes)
        info = {d.name: d for d in session.detectors}
        self.assertEqual(info["alarm"].kind, "group")
        self.assertEqual(info["spe"].kind, "multivariate")
        self.assertEqual(info["rls_c"].evidence, "fault_state")  # held
        self.assertEqual(info["spe"].evidence, "change")         # its delta keeps learning
        self.assertEqual(info["alarm"].evidence, "change")       # one member sees changes only
        self.assertEqual(info["rls_c"].s2_meaning, "flow coefficient low: leak or blockage in the section")

    def test_changes_mode_reports_exactly_the_flag_and_state_changes_of_detect(self):
        with self.writer.create_session("py_changes", harness.CONFIG) as session:
            result = session.stream(self.t_ns, self.columns, batch_samples=1000, mode="changes")
        got = [(c.sequence, c.detector, c.flags, STATE_NAMES[c.state]) for c in result.changes]
        # From detect's table: the samples where a detector's flag bits or state differ from the
        # previous sample's (the first sample counts as a change for every detector).
        want = []
        names = session.detectors
        columns = []
        for info in names:
            bits = (self.table["%s.%s" % (info.name, info.s1_flag)]
                    | (self.table["%s.%s" % (info.name, info.s2_flag)] << 1)
                    | (self.table[info.name + ".delta_at_floor"] << 2))
            columns.append((bits, self.table[info.name + ".state"]))
        for i in range(len(self.t_ns)):
            for d, (bits, states) in enumerate(columns):
                if i == 0 or bits[i] != bits[i - 1] or states[i] != states[i - 1]:
                    want.append((i, d, int(bits[i]), states[i]))
        self.assertEqual(sorted(got), sorted(want))
        self.assertEqual(len(got), len(want))
        self.assertEqual(len(result.outputs), 0)

    def test_a_session_left_open_on_request_stays_open_and_closes_later(self):
        with self.writer.create_session("py_keep", harness.CONFIG, close_on_exit=False) as session:
            session.stream(self.t_ns[:1000], {k: v[:1000] for k, v in self.columns.items()})
        again = self.writer.get_session(session.id)
        self.assertEqual(again.state, "open")
        self.assertEqual(again.info.counts.samples_processed, 1000)
        self.assertIn(session.id, [s.session_id for s in self.writer.list_sessions()])
        summary = self.writer.close_session(session.id, "done")
        self.assertEqual(summary.close_reason, "done")
        self.assertEqual(self.writer.get_session(session.id).state, "closed")

    def test_an_exception_in_the_block_still_closes_the_session(self):
        with self.assertRaises(ZeroDivisionError):
            with self.writer.create_session("py_raise", harness.CONFIG) as session:
                1 / 0
        self.assertEqual(self.writer.get_session(session.id).state, "closed")
        self.assertIn("ZeroDivisionError", session.summary.close_reason)

    def test_a_wrong_token_is_unauthenticated(self):
        with hc.Client(self.server.address, "not-a-token") as client:
            with self.assertRaises(hc.HotfireError) as caught:
                client.list_sessions()
        self.assertEqual(caught.exception.code, grpc.StatusCode.UNAUTHENTICATED)

    def test_another_tenants_session_does_not_exist(self):
        session = self.writer.create_session("py_tenant", harness.CONFIG)
        with hc.Client(self.server.address, harness.token("demo", "writer")) as other:
            with self.assertRaises(hc.HotfireError) as caught:
                other.get_session(session.id)
        self.assertEqual(caught.exception.code, grpc.StatusCode.NOT_FOUND)
        self.assertIn(session.id, caught.exception.message)
        session.close()

    def test_a_viewer_may_not_create_sessions(self):
        with hc.Client(self.server.address, harness.token("mascotte", "viewer")) as viewer:
            with self.assertRaises(hc.HotfireError) as caught:
                viewer.create_session("py_viewer", harness.CONFIG)
        self.assertEqual(caught.exception.code, grpc.StatusCode.PERMISSION_DENIED)

    def test_an_invalid_configuration_is_invalid_argument_naming_the_field(self):
        with open(harness.CONFIG) as f:
            config = json.load(f)
        config["detectors"][0]["delta"]["theta"] = {"samples": 1}
        with self.assertRaises(hc.HotfireError) as caught:
            self.writer.create_session("py_bad_config", config)
        self.assertEqual(caught.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("detectors[0].delta.theta", caught.exception.message)

    def test_a_batch_missing_a_channel_is_refused_before_sending(self):
        with self.writer.create_session("py_bad_batch", harness.CONFIG) as session:
            with session.streamer() as streamer:
                columns = {k: v[:10] for k, v in self.columns.items() if k != "q"}
                with self.assertRaises(hc.HotfireError) as caught:
                    streamer.send(self.t_ns[:10], columns)
                self.assertEqual(caught.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
                self.assertIn("'q'", caught.exception.message)
                self.assertEqual(streamer.send(self.t_ns[:10], {k: v[:10] for k, v in self.columns.items()}), 0)

    def test_alarms_are_acknowledged_and_recorded_with_who(self):
        with self.writer.create_session("py_ack", harness.CONFIG) as session:
            result = session.stream(self.t_ns, self.columns, batch_samples=2000)
            raised = [e for e in result.events if e.kind == "raised"]
            self.assertGreater(len(raised), 0)
            with hc.Client(self.server.address, harness.token("mascotte", "operator")) as operator:
                ack = operator.acknowledge(session.id, raised[0].id, "conductor", "seen on the bench")
        self.assertEqual(ack.kind, "acknowledged")
        self.assertEqual(ack.episode_event_id, raised[0].id)
        self.assertEqual(ack.acknowledged_by, "conductor")
        episode = [e for e in session.summary.episodes if e.raised_event_id == raised[0].id]
        self.assertEqual(len(episode), 1)
        self.assertEqual(episode[0].acknowledged_by, ("conductor",))

    def test_a_callback_that_raises_stops_the_stream_with_internal(self):
        def fail(event):
            raise RuntimeError("dashboard down")
        with self.writer.create_session("py_callback", harness.CONFIG) as session:
            with self.assertRaises(hc.HotfireError) as caught:
                session.stream(self.t_ns, self.columns, batch_samples=5000, on_event=fail)
        self.assertEqual(caught.exception.code, grpc.StatusCode.INTERNAL)
        self.assertIn("dashboard down", caught.exception.message)

    def test_a_watcher_sees_the_session_its_events_and_its_close(self):
        session = self.writer.create_session("py_watch", harness.CONFIG)
        with hc.Client(self.server.address, harness.token("mascotte", "viewer")) as viewer:
            watch = viewer.watch(session.id, max_points_per_second=1)
            items = iter(watch)
            kind, first = next(items)  # the session first: the watcher is registered
            self.assertEqual((kind, first.session_id), ("session", session.id))
            result = session.stream(self.t_ns, self.columns, batch_samples=5000)
            session.close()
            seen = list(items)
        events = [v.id for k, v in seen if k == "event"]
        self.assertEqual(events[:len(result.events)], [e.id for e in result.events])
        self.assertEqual(seen[-1][0], "notice")

    def test_decimated_watch_envelopes_hold_exactly_the_offline_extremes_of_their_samples(self):
        session = self.writer.create_session("py_watch_series", harness.CONFIG)
        with hc.Client(self.server.address, harness.token("mascotte", "viewer")) as viewer:
            items = iter(viewer.watch(session.id, max_points_per_second=20))
            kind, first = next(items)
            self.assertEqual(kind, "session")
            series = hc.DecimatedSeries.from_session(first)
            session.stream(self.t_ns, self.columns, batch_samples=1000)
            session.close()
            for kind, value in items:
                if kind == "outputs":
                    series.add(value)
        # 1 kHz at 20 points per second: buckets of 50 samples, every sample in exactly one.
        self.assertEqual(int(series.samples.sum()), len(self.t_ns))
        self.assertTrue(np.all(series.samples == 50))
        # Each bucket's rows of detect's table, found by time (the buckets' spans are exact).
        time_ns = self.table["time_ns"]
        lo = np.searchsorted(time_ns, series.t_start_ns, side="left")
        hi = np.searchsorted(time_ns, series.t_end_ns, side="right")
        self.assertTrue(np.array_equal(hi - lo, series.samples))
        checked = 0
        for name in series.detector_names:
            det = series.detector(name)
            for series_name in ("residual", "delta", "s1", "s2"):
                values = self.table["%s.%s" % (name, series_name)]
                for b in range(len(series)):
                    v = values[lo[b]:hi[b]]
                    finite = v[~np.isnan(v)]
                    got = [det[series_name + "_min"][b], det[series_name + "_max"][b]]
                    if finite.size == 0:  # a bucket of NaN only (warm-up): a NaN envelope
                        self.assertTrue(np.isnan(got).all(), "%s.%s bucket %d" % (name, series_name, b))
                    else:  # the exact extremes, bit for bit
                        self.assertTrue(harness.same_bits(got, [finite.min(), finite.max()]),
                                        "%s.%s bucket %d: %s" % (name, series_name, b, got))
                    checked += 1
        self.assertEqual(checked, 4 * len(series.detector_names) * 1200)
        frame = series.to_dataframe("rls_c")
        self.assertEqual(len(frame), 1200)
        self.assertIn("residual_max", frame.columns)

    def test_the_examples_run_against_a_server_and_write_their_figures(self):
        out = tempfile.mkdtemp(prefix="hotfire_pyclient_examples_")
        env = dict(os.environ, HOTFIRE_TOKEN=harness.token("mascotte", "writer"), MPLBACKEND="Agg")
        examples = os.path.join(harness.SOURCE, "clients", "python", "examples")
        subprocess.run([sys.executable, os.path.join(examples, "stream_recording.py"), "--server",
                        self.server.address, "--recording", harness.RECORDING, "--config", harness.CONFIG,
                        "--labels", harness.LABELS, "--out_dir", out], check=True, env=env,
                       stdout=subprocess.DEVNULL)
        for name in ("flags.png", "residual_rls_c.png", "cusum_rls_c.png", "residual_ekf_p_out.png"):
            self.assertGreater(os.path.getsize(os.path.join(out, name)), 10000, name)
        with open(os.path.join(out, "outputs_python.csv")) as f:
            self.assertEqual(f.readline().rstrip("\n").split(","), self.header)
        compared = subprocess.run([sys.executable, os.path.join(examples, "compare_configs.py"), "--server",
                                   self.server.address, "--recording", harness.RECORDING, "--labels",
                                   harness.LABELS, os.path.join(harness.SOURCE, "configs", "paper", "rls_std_tdet3.json"),
                                   os.path.join(harness.SOURCE, "configs", "paper", "rls_max_theta10.json")],
                                  check=True, env=env, capture_output=True, text=True).stdout
        self.assertEqual(compared.count("leak: first alarm"), 2, compared)


class PythonArchiveTest(unittest.TestCase):
    """A server with --data_dir keeps closed runs in its archive; list_sessions(archived=True)
    reads them after the live registry has forgotten them."""

    def test_a_forgotten_run_is_listed_from_the_archive_with_its_filters(self):
        import datetime
        import time
        directory = tempfile.mkdtemp(prefix="hotfire_pyarchive_")
        data = os.path.join(directory, "data")
        os.mkdir(data)
        server = harness.Hotfired(directory, ["--data_dir=" + data, "--closed_retention_s=1"])
        try:
            with hc.Client(server.address, harness.token("mascotte", "writer")) as writer:
                t_ns, columns = hc.read_recording(harness.RECORDING)
                with writer.create_session("py_archived", harness.CONFIG) as session:
                    session.stream(t_ns[:2000], {k: v[:2000] for k, v in columns.items()})
                for _ in range(100):  # archived within a pass (1 s), forgotten a retention later
                    live = [s.session_id for s in writer.list_sessions(include_closed=True)]
                    if session.id not in live:
                        break
                    time.sleep(0.1)
                self.assertNotIn(session.id, live)
                archived = writer.list_sessions(archived=True)
                self.assertEqual([s.session_id for s in archived], [session.id])
                self.assertTrue(archived[0].archived)
                self.assertEqual(archived[0].counts.samples_processed, 2000)
                self.assertEqual(len(writer.list_sessions(archived=True, state="closed")), 1)
                self.assertEqual(writer.list_sessions(archived=True, state="EXPIRED"), [])
                later = datetime.datetime.now(datetime.timezone.utc) + datetime.timedelta(hours=1)
                self.assertEqual(writer.list_sessions(archived=True, created_after=later), [])
                self.assertEqual(len(writer.list_sessions(archived=True, created_before=later)), 1)
                with self.assertRaises(ValueError):
                    writer.list_sessions(archived=True, created_after=datetime.datetime.now())
                again = writer.get_session(session.id)
                self.assertEqual(again.state, "closed")
                self.assertTrue(again.info.archived)
        finally:
            server.stop()


if __name__ == "__main__":
    unittest.main()
