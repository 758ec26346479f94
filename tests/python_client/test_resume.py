"""The Python Streamer's resume, under the scenarios of tests/data/resume_scenarios.json (the
C++ client runs the same file: tests/client/resume_scenarios_test.cc).

Each scenario streams the whole reference run through cutting_proxy.CuttingProxy to a real
hotfired and checks: the proxy cut where the scenario says; the streamer re-attached; the
outputs are `hotfire detect`'s bit for bit (every sample once, in order: nothing lost or
doubled); the events are ids 1..N, each once, and their episodes are detect's.
"""

import json
import tempfile
import unittest

import harness
import numpy as np
from cutting_proxy import CuttingProxy

import hotfire_client as hc


class ResumeScenarioTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hotfire_pyclient_resume_")
        cls.server = harness.Hotfired(cls.dir)
        cls.token = harness.token("demo", "writer")
        cls.direct = hc.Client(cls.server.address, cls.token)
        cls.t_ns, cls.columns = hc.read_recording(harness.RECORDING)
        cls.header, cls.table, cls.episodes = harness.offline()

    @classmethod
    def tearDownClass(cls):
        cls.direct.close()
        cls.server.stop()

    def run_scenario(self, scenario):
        proxy = CuttingProxy(self.server.port, scenario["connections"])
        try:
            # Unary calls go direct; only the stream goes through the proxy.
            session = self.direct.create_session("py_resume_" + scenario["name"], harness.CONFIG)
            with hc.Client("127.0.0.1:%d" % proxy.port, self.token) as proxied:
                attaches = []
                streamer = hc.Streamer(proxied, session.id, give_up_after_s=120, on_attached=attaches.append,
                                       max_unacked_samples=scenario.get("max_unacked_samples",
                                                                        self.max_unacked_samples))
                streamer.start()
                streamer.send_all(self.t_ns, self.columns, scenario["batch_samples"])
                result = streamer.finish()
            summary = session.close()
        finally:
            proxy.close()
        return proxy, result, summary, attaches

    def check(self, scenario):
        proxy, result, summary, attaches = self.run_scenario(scenario)
        name = scenario["name"]
        expect = scenario.get("expect", {})
        if expect.get("replayed_outputs"):
            self.assertTrue(any(a.resumed and a.replayed_outputs_from < a.next_sequence for a in attaches),
                            (name, "no re-attach was owed outputs"))
        if expect.get("replayed_events"):
            self.assertTrue(any(a.resumed and a.replayed_events > 0 for a in attaches),
                            (name, "no re-attach was owed events"))
        self.assertEqual(proxy.cuts, len(scenario["connections"]), name)
        self.assertEqual(result.stats.attaches, len(scenario["connections"]) + 1, (name, result.stats))
        out = result.outputs
        self.assertTrue(np.array_equal(out.sequence, np.arange(len(self.t_ns))), name)
        problems = harness.dataframe_mismatches(result.to_dataframe(), self.header, self.table)
        self.assertEqual(problems, [], name)
        ids = [e.id for e in result.events]
        # Every event of the run once, in order: those streamed, plus those closing added.
        all_ids = [e.id for e in summary.events]
        self.assertEqual(all_ids, list(range(1, len(all_ids) + 1)), name)
        self.assertEqual(ids, all_ids[:len(ids)], name)
        self.assertEqual([e.id for e in summary.events[:len(ids)]], ids)
        got = [(e.detector, e.direction, e.flag, e.start_ns, e.end_ns) for e in summary.episodes]
        self.assertEqual(got, self.episodes, name)
        streamed = [(e.detector, e.direction, e.flag, e.start_ns, e.end_ns) for e in result.episodes]
        self.assertEqual(streamed, got[:len(streamed)], name)
        self.assertEqual(summary.session.counts.samples_processed, len(self.t_ns), name)
        self.assertEqual(summary.session.counts.samples_rejected, 0, name)
        return result


def _load_file():
    with open(harness.SCENARIOS) as f:
        return json.load(f)


ResumeScenarioTest.max_unacked_samples = _load_file()["max_unacked_samples"]


# One test per scenario of the file, named after it.
for _scenario in _load_file()["scenarios"]:
    def _test(self, scenario=_scenario):
        self.check(scenario)
    _test.__doc__ = _scenario["what"]
    setattr(ResumeScenarioTest, "test_%s_loses_and_doubles_nothing" % _scenario["name"], _test)


if __name__ == "__main__":
    unittest.main()
