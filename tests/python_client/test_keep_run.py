"""Keep the run (hotfire_client.KeptRun) against two real hotfired on loopback, without
--data_dir: the first is killed with SIGKILL in the middle of the reference run after an alarm
was acknowledged there; the run moves to the second and completes. Its outputs are `hotfire
detect`'s bit for bit, each alarm is delivered once (by kind, detector, direction and start),
and the second server's record holds the acknowledgement."""

import os
import tempfile
import threading
import time
import unittest

import harness

import hotfire_client as hc


def wait_for(predicate, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return predicate()


class KeepRunTest(unittest.TestCase):
    def test_a_run_whose_server_is_killed_moves_to_the_next_server_and_completes_as_detect_would(self):
        directory = tempfile.mkdtemp(prefix="hotfire_pykeep_")
        os.makedirs(os.path.join(directory, "a"))
        os.makedirs(os.path.join(directory, "b"))
        first = harness.Hotfired(os.path.join(directory, "a"))
        second = harness.Hotfired(os.path.join(directory, "b"))
        # Nothing of theirs is kept after the test: killed rather than drained (which takes seconds).
        self.addCleanup(second.kill)
        self.addCleanup(first.kill)
        header, table, episodes = harness.offline()
        t_ns, columns = hc.read_recording(harness.RECORDING)
        events = []
        lock = threading.Lock()

        def on_event(event):
            with lock:
                events.append(event)

        def seen(kind):
            with lock:
                return [e for e in events if e.kind == kind]

        moves = []
        client = hc.Client(first.address, harness.token("mascotte", "writer"))
        self.addCleanup(client.close)
        run = client.keep_run("py_kept", harness.CONFIG, servers=[second.address], move_after_s=1.0,
                              on_event=on_event, on_moved=moves.append)
        batch = 2000

        def send_through(end):
            for begin in range(send_through.sent, end, batch):
                run.send(t_ns[begin:begin + batch], {k: v[begin:begin + batch] for k, v in columns.items()})
            send_through.sent = end
        send_through.sent = 0

        # Up to 38 s: the first alarm is raised; acknowledged through the run, its event back.
        send_through(38000)
        self.assertTrue(wait_for(lambda: seen("raised")), "no alarm raised by 38 s")
        raised = seen("raised")[0]
        self.assertEqual((raised.detector_name, raised.start_ns), ("p_out_cusum", 37363000000))
        run.acknowledge(raised.id, "alice", "valve checked")
        self.assertTrue(wait_for(lambda: seen("acknowledged")), "the acknowledgement did not come back")
        self.assertTrue(wait_for(lambda: run.stats().processed_through == 37999))
        first.kill()
        send_through(len(t_ns))
        summary = run.close("done")
        result = run.result()

        self.assertEqual(len(moves), 1)
        self.assertEqual(moves[0].target, second.address)
        self.assertEqual(run.kept_bytes, len(t_ns) * 8 * (1 + len(columns)))
        self.assertEqual(summary.session.next_sequence, len(t_ns))
        # detect's outputs bit for bit, each sample once; its episodes from the second session.
        self.assertEqual(harness.dataframe_mismatches(result.to_dataframe(), header, table), [])
        got = [(e.detector, e.direction, e.flag, e.start_ns, e.end_ns) for e in summary.episodes]
        self.assertEqual(got, episodes)
        # Each event once, in increasing run ids; the episodes raised and cleared once each.
        keys = [(e.kind, e.detector, e.direction, e.start_ns, e.acknowledged_by) for e in events]
        self.assertEqual(len(keys), len(set(keys)), "an event delivered twice")
        ids = [e.id for e in events]
        self.assertEqual(ids, sorted(set(ids)))
        self.assertEqual(len(seen("raised")), len(episodes))
        self.assertEqual(len(seen("cleared")), len(episodes))
        self.assertEqual([(e.acknowledged_by, e.start_ns) for e in seen("acknowledged")],
                         [("alice", 37363000000)])
        self.assertEqual([e.id for e in result.events], ids)
        # The second server's record of the run has alice's acknowledgement of that episode.
        acks = [e for e in summary.events if e.kind == "acknowledged"]
        self.assertEqual([(a.detector_name, a.start_ns, a.acknowledged_by, a.note) for a in acks],
                         [("p_out_cusum", 37363000000, "alice", "valve checked")])

    def test_a_batch_past_the_memory_limit_is_refused_and_not_sent_until_keeping_stops(self):
        directory = tempfile.mkdtemp(prefix="hotfire_pykeep_limit_")
        server = harness.Hotfired(directory)
        self.addCleanup(server.kill)
        t_ns, columns = hc.read_recording(harness.RECORDING)
        per_sample = 8 * (1 + len(columns))
        with hc.Client(server.address, harness.token("mascotte", "writer")) as client:
            run = client.keep_run("py_kept_limit", harness.CONFIG, max_bytes=1000 * per_sample)
            run.send(t_ns[:1000], {k: v[:1000] for k, v in columns.items()})
            with self.assertRaises(hc.HotfireError) as caught:
                run.send(t_ns[1000:1001], {k: v[1000:1001] for k, v in columns.items()})
            self.assertEqual(caught.exception.code.name, "RESOURCE_EXHAUSTED")
            self.assertIn("the batch at sequence 1000 (1 samples)", caught.exception.message)
            self.assertIn("(1000 samples kept); it was not sent", caught.exception.message)
            # Past the limit the caller may go on unkept: the refused sample and the next are sent.
            run.stop_keeping()
            self.assertEqual(run.kept_bytes, 0)
            self.assertEqual(run.send(t_ns[1000:1002], {k: v[1000:1002] for k, v in columns.items()}), 1000)
            summary = run.close("limit")
            self.assertEqual(summary.session.next_sequence, 1002)


if __name__ == "__main__":
    unittest.main()
