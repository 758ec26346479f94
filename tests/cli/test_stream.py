"""End-to-end tests of `hotfire stream` (clients/cli/stream_command.cc, docs/cli.md): the real
`hotfire` reading the reference run from a pipe, as a DAQ program would feed it, into a real
hotfired on 127.0.0.1 (harness.Hotfired: its own server on an ephemeral port, the example
tenants).

- Liveness: the recording is written in pieces (lines cut in the middle) and the pipe is left
  open after the first fault; an alarm line must be printed while the input has not ended. Then
  the rest, and --out_dir's files are `hotfire detect`'s byte for byte.
- A malformed line mid-stream: the error names its line and column, the rows before it are in
  the session (closed, with its summary printed), --out_dir is not written, exit 1.
- A header-only stdin: exit 1, "no samples", and no session is created.
- SIGINT: what was read is streamed, the session closed, the files equal detect's on the same
  lines, exit 130.
- A channel whose first samples do not look like its declared unit is warned of, as detect does;
  --format json prints replay's document.

No timing assertion: every wait has a generous deadline that only keeps a broken build from
hanging the suite. Run by /usr/bin/python3; PYTHONPATH holds tests/python_client (harness.py).
"""

import json
import os
import select
import shutil
import signal
import subprocess
import tempfile
import time
import unittest

import harness

CONFIG = harness.CONFIG
DEADLINE_S = 120


def read_lines():
    with open(harness.RECORDING, "rb") as f:
        return f.read().splitlines(keepends=True)


class StreamTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hotfire_stream_")
        cls.server = harness.Hotfired(cls.dir)
        cls.token = harness.token("demo", "writer")
        cls.lines = read_lines()
        cls.detect_dir = os.path.join(cls.dir, "detect")
        subprocess.run([harness.CLI, "detect", "--quiet", "--recording", harness.RECORDING, "--config", CONFIG,
                        "--out_dir", cls.detect_dir], check=True, stdout=subprocess.DEVNULL)

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()
        shutil.rmtree(cls.dir, ignore_errors=True)

    def env(self):
        return dict(os.environ, HOTFIRE_TOKEN=self.token)

    def start(self, run_id, out_dir=None, extra=()):
        args = [harness.CLI, "stream", "--server", self.server.address, "--config", CONFIG, "--run_id", run_id]
        if out_dir:
            args += ["--out_dir", out_dir]
        # Unbuffered: select() on stdout must see every byte the program printed.
        return subprocess.Popen(args + list(extra), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, env=self.env(), bufsize=0)

    def sessions_json(self, *args):
        r = subprocess.run([harness.CLI, "sessions", *args, "--format", "json", "--server", self.server.address],
                           capture_output=True, text=True, env=self.env(), timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        return json.loads(r.stdout)

    def read_until(self, stream, needle, deadline_s=DEADLINE_S):
        """Lines of `stream` up to and including the first that holds `needle` (None at EOF)."""
        seen = []
        end = time.monotonic() + deadline_s
        while time.monotonic() < end:
            ready, _, _ = select.select([stream], [], [], 1.0)
            if not ready:
                continue
            line = stream.readline()
            if not line:
                return None, seen
            seen.append(line.decode())
            if needle in seen[-1]:
                return seen[-1], seen
        self.fail("no %r within %d s; got %r" % (needle, deadline_s, seen))

    def test_alarms_print_while_the_pipe_is_open_and_the_files_are_detects(self):
        out = os.path.join(self.dir, "live")
        p = self.start("live", out)
        # The first episode starts at 37.363 s (sample 37363): send 40 000 samples in pieces cut
        # in the middle of lines, with pauses, then keep the pipe open.
        first = b"".join(self.lines[:40001])
        pieces = [first[:1000], first[1000:250_000], first[250_000:1_000_000], first[1_000_000:]]
        for piece in pieces:
            p.stdin.write(piece)
            p.stdin.flush()
            time.sleep(0.1)  # a DAQ's pace; not asserted on
        line, _ = self.read_until(p.stdout, "RAISED")
        self.assertIsNotNone(line, "stdout ended before any alarm")
        self.assertIn("p_out_cusum p_out_below_reference", line)
        self.assertIsNone(p.poll(), "stream ended while its input was still open")
        rest, err = p.communicate(b"".join(self.lines[40001:]), timeout=DEADLINE_S)
        self.assertEqual(p.returncode, 0, err.decode())
        self.assertIn("samples: 60000 processed", rest.decode())
        for name in ("outputs.csv", "episodes.csv"):
            with open(os.path.join(out, name), "rb") as got, open(os.path.join(self.detect_dir, name), "rb") as want:
                self.assertTrue(got.read() == want.read(), name + " differs from detect's")

    def test_a_malformed_line_names_it_and_the_rows_before_it_stay_in_the_session(self):
        out = os.path.join(self.dir, "bad")
        p = self.start("bad_line", out)
        data = b"".join(self.lines[:1001]) + b"1000000000,12.5,oops,1,2,3\n" + b"".join(self.lines[1002:3000])
        stdout, stderr = p.communicate(data, timeout=DEADLINE_S)
        stderr = stderr.decode()
        self.assertEqual(p.returncode, 1, stderr)
        # Line 1002 of the input (the header is line 1), its third field.
        self.assertIn("hotfire stream: stdin:1002:3: 'oops' is not a number; the 1000 samples before it were streamed "
                      "and session ", stderr)
        self.assertIn("--out_dir is not written", stderr)
        self.assertFalse(os.path.exists(os.path.join(out, "outputs.csv")))
        self.assertFalse(os.path.exists(os.path.join(out, "episodes.csv")))
        self.assertIn("samples: 1000 processed", stdout.decode())
        session = [s for s in self.sessions_json("list", "--include_closed")["sessions"] if s["run_id"] == "bad_line"]
        self.assertEqual(len(session), 1, session)
        self.assertEqual(session[0]["state"], "SESSION_STATE_CLOSED")
        self.assertEqual(int(session[0]["counts"]["samples_processed"]), 1000)

    def test_a_header_only_stdin_streams_nothing_and_creates_no_session(self):
        p = self.start("header_only", os.path.join(self.dir, "header_only"))
        _, stderr = p.communicate(self.lines[0], timeout=DEADLINE_S)
        self.assertEqual(p.returncode, 1, stderr)
        self.assertIn("stdin: no samples: the recording has a header (line 1) but no data line; no session was created",
                      stderr.decode())
        runs = [s["run_id"] for s in self.sessions_json("list", "--include_closed").get("sessions", [])]
        self.assertNotIn("header_only", runs)

    def test_a_channel_not_in_its_declared_unit_is_warned_of_from_the_first_samples(self):
        with open(CONFIG) as f:
            text = f.read()
        wrong = text.replace('{"name": "p_in", "unit": "Pa"', '{"name": "p_in", "unit": "bar"')
        self.assertNotEqual(wrong, text)
        config = os.path.join(self.dir, "p_in_in_bar.json")
        with open(config, "w") as f:
            f.write(wrong)
        r = subprocess.run([harness.CLI, "stream", "--server", self.server.address, "--config", config, "--run_id",
                            "unit_warning", "--quiet"], input=b"".join(self.lines[:2001]), capture_output=True,
                           env=self.env(), timeout=DEADLINE_S)
        self.assertEqual(r.returncode, 0, r.stderr.decode())  # advisory: the run goes on
        self.assertIn("channel p_in declared in bar has median", r.stderr.decode())
        self.assertIn("is it in Pa?", r.stderr.decode())

    def test_format_json_prints_one_document_with_the_runs_counts(self):
        out = os.path.join(self.dir, "json")
        p = self.start("as_json", out, ["--format", "json"])
        stdout, stderr = p.communicate(b"".join(self.lines[:40001]), timeout=DEADLINE_S)
        self.assertEqual(p.returncode, 0, stderr.decode())
        document = json.loads(stdout)  # stdout is the document alone
        self.assertEqual(document["run_id"], "as_json")
        self.assertTrue(document["closed"])
        self.assertEqual(document["samples_acknowledged"], 40000)
        self.assertEqual(document["summary"]["session"]["counts"]["samples_processed"], "40000")
        self.assertEqual(document["outputs_file"], os.path.join(out, "outputs.csv"))
        self.assertIn("RAISED", stderr.decode())  # the live alarm lines, off stdout
        with open(os.path.join(out, "episodes.csv")) as f:
            self.assertEqual(document["episodes"], len(f.read().splitlines()) - 1)

    def test_sigint_streams_what_was_read_closes_the_session_and_exits_130(self):
        out = os.path.join(self.dir, "interrupted")
        p = self.start("interrupted", out)
        # 4999 samples, not a multiple of --batch_samples (50): the last 49 reach the server only
        # because the oldest of them has waited --max_delay_ms while the pipe stays open.
        p.stdin.write(b"".join(self.lines[:5000]))
        p.stdin.flush()
        # Wait until the server holds all 4999 samples (pipe still open), then Ctrl-C.
        end = time.monotonic() + DEADLINE_S
        while time.monotonic() < end:
            found = [s for s in self.sessions_json("list").get("sessions", []) if s["run_id"] == "interrupted"]
            if found and int(found[0].get("next_sequence", 0)) == 4999:
                break
            time.sleep(0.2)
        else:
            self.fail("the server never held the 4999 samples")
        p.send_signal(signal.SIGINT)
        # The pipe stays open (communicate() would close it: an end of input, not a signal); what
        # the program prints is a few lines, well within the pipes' buffers.
        p.wait(timeout=DEADLINE_S)
        stdout, stderr = p.stdout.read(), p.stderr.read()
        for pipe in (p.stdin, p.stdout, p.stderr):
            pipe.close()
        self.assertEqual(p.returncode, 130, stderr.decode())
        self.assertIn("stopped by Interrupt: the 4999 samples read in whole lines were streamed", stderr.decode())
        self.assertIn("samples: 4999 processed", stdout.decode())
        # The files are detect's on those 4999 lines.
        prefix = os.path.join(self.dir, "first4999.csv")
        with open(prefix, "wb") as f:
            f.write(b"".join(self.lines[:5000]))
        want = os.path.join(self.dir, "detect4999")
        subprocess.run([harness.CLI, "detect", "--quiet", "--recording", prefix, "--config", CONFIG, "--out_dir", want],
                       check=True, stdout=subprocess.DEVNULL)
        for name in ("outputs.csv", "episodes.csv"):
            with open(os.path.join(out, name), "rb") as got, open(os.path.join(want, name), "rb") as w:
                self.assertTrue(got.read() == w.read(), name + " differs from detect's on the same lines")


if __name__ == "__main__":
    unittest.main()
