"""The v1 API conventions as the Python client sees them: the CUSUM's threshold factor under its
new name (the old JSON key "lambda" still read), and a session lost with its server instance
raised as ABORTED with the session-lost reason (start the run again), not UNAVAILABLE (retry)."""

import json
import tempfile
import unittest

import grpc
import harness

import hotfire_client as hc


class LegacyConfigKeysTest(unittest.TestCase):
    def test_the_old_lambda_key_reads_as_threshold_factor(self):
        with open(harness.CONFIG, encoding="utf-8") as f:
            current = json.load(f)
        detectors = [d for d in current["detectors"] if "threshold_factor" in d.get("cusum", {})]
        self.assertTrue(detectors, "the reference configuration sets no threshold_factor")
        detectors[0]["cusum"]["threshold_factor"] = 7.5  # not the default, so a dropped key shows
        old = json.loads(json.dumps(current))
        for d in old["detectors"]:
            if "threshold_factor" in d.get("cusum", {}):
                d["cusum"]["lambda"] = d["cusum"].pop("threshold_factor")
        new_message = hc.load_config(current)
        self.assertEqual(new_message.detectors[0].cusum.threshold_factor, 7.5)
        self.assertEqual(hc.load_config(old), new_message)
        self.assertEqual(hc.load_config(json.dumps(old)), new_message)
        # A string value "lambda" is a value, not a key: kept.
        old["run_id"] = "lambda"
        self.assertEqual(hc.load_config(old).run_id, "lambda")

    def test_a_misspelt_key_is_still_an_error_naming_it(self):
        with self.assertRaises(ValueError) as caught:
            hc.load_config('{"detectors": [{"name": "a", "cusum": {"lamda": 2}}]}')
        self.assertIn("lamda", str(caught.exception))


class SessionLostTest(unittest.TestCase):
    def test_a_session_of_another_instance_is_aborted_with_the_session_lost_reason(self):
        first_dir, second_dir = tempfile.mkdtemp(prefix="hotfire_lost_a_"), tempfile.mkdtemp(prefix="hotfire_lost_b_")
        first, second = harness.Hotfired(first_dir), harness.Hotfired(second_dir)
        try:
            with hc.Client(first.address, harness.token("mascotte", "writer")) as a:
                session = a.create_session("py_lost", harness.CONFIG)
                session_id = session.id
            with hc.Client(second.address, harness.token("mascotte", "writer")) as b:
                with self.assertRaises(hc.HotfireError) as caught:
                    b.get_session(session_id)
            error = caught.exception
            self.assertEqual(error.code, grpc.StatusCode.ABORTED)
            self.assertEqual(error.reason, "session-lost")
            self.assertTrue(error.session_lost)
            self.assertIn(session_id, error.message)
            # An id of no instance's boot (the old form): NOT_FOUND, not lost.
            with hc.Client(second.address, harness.token("mascotte", "writer")) as b:
                with self.assertRaises(hc.HotfireError) as missing:
                    b.get_session("s-0000000000000000")
            self.assertEqual(missing.exception.code, grpc.StatusCode.NOT_FOUND)
            self.assertFalse(missing.exception.session_lost)
        finally:
            first.stop()
            second.stop()


if __name__ == "__main__":
    unittest.main()
