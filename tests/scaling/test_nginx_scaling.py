"""Hotfire past one machine: three real hotfired behind a real nginx (Debian's, configured by
deploy/nginx/), thirty concurrent replays of the reference run through it, one instance killed
mid-run and brought back (docs/scaling.md).

What it shows:
  - each run's session lives on one instance, and every run's files equal `hotfire detect`'s;
  - streams live past nginx's 60 s defaults (100 s each here) without a break, while the same
    stream through an nginx with the default limits breaks (the control);
  - killing an instance: its runs end with "session lost" (ABORTED + hotfire-reason, not
    NOT_FOUND), `hotfire replay` starts each again from its recording on an instance the proxy
    routes it to now, runs on the other instances see nothing, and new runs go to the others;
  - the instance returning: the run ids that had moved away hash to it again (and only they),
    runs already restarted elsewhere stay where they are (pinned by x-hotfire-instance) and end
    there, and a call on such a run without the pin would now find its session lost.
"""

import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python_client"))
import harness  # noqa: E402

import hotfire_client as hc  # noqa: E402

NGINX = "/usr/sbin/nginx"
NGINX_DIR = os.path.join(harness.SOURCE, "deploy", "nginx")
RUNS = 30
SPEED = 0.6  # the 60 s recording lasts 100 s: past nginx's 60 s defaults
INSTANCES = ("hotfired-0", "hotfired-1", "hotfired-2")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port, process, what, timeout_s=30):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError("%s exited with %s" % (what, process.returncode))
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise RuntimeError("%s is not listening on %d" % (what, port))


class Nginx:
    """nginx in the foreground on a loopback port, with the shipped hotfire-grpc.conf (or, for
    the control, a bare grpc_pass with nginx's defaults) and upstreams from make-upstreams.py."""

    def __init__(self, directory, upstreams, shipped=True):
        os.makedirs(directory, exist_ok=True)
        self.port = free_port()
        with open(os.path.join(directory, "upstreams.conf"), "w") as f:
            f.write(subprocess.run([sys.executable, os.path.join(NGINX_DIR, "make-upstreams.py"), *upstreams],
                                   check=True, capture_output=True, text=True).stdout)
        server = ("include %s;" % os.path.join(NGINX_DIR, "hotfire-grpc.conf") if shipped
                  else "location / { grpc_pass grpc://$hotfire_upstream; }")
        self.error_log = os.path.join(directory, "error.log")
        conf = os.path.join(directory, "nginx.conf")
        with open(conf, "w") as f:
            f.write("""worker_processes 1;
daemon off;
pid %(d)s/nginx.pid;
error_log %(log)s info;
events { worker_connections 1024; }
http {
    access_log off;
    client_body_temp_path %(d)s/body;
    include %(d)s/upstreams.conf;
    server {
        listen 127.0.0.1:%(port)d http2;
        %(server)s
    }
}
""" % {"d": directory, "log": self.error_log, "port": self.port, "server": server})
        self._process = subprocess.Popen([NGINX, "-p", directory, "-c", conf], stdout=subprocess.DEVNULL,
                                         stderr=subprocess.DEVNULL, preexec_fn=harness._die_with_parent)
        wait_for_port(self.port, self._process, "nginx")

    @property
    def address(self):
        return "127.0.0.1:%d" % self.port

    def log(self):
        with open(self.error_log, errors="replace") as f:
            return f.read()

    def stop(self):
        if self._process.poll() is None:
            self._process.send_signal(signal.SIGQUIT)
            try:
                self._process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()


class Instance:
    """One hotfired instance with a stable name and port (its lives are separate processes)."""

    def __init__(self, directory, name):
        self.directory, self.name, self.port, self.lives = directory, name, 0, 0
        self.server = None
        self.start()

    def start(self):
        self.lives += 1
        life_dir = os.path.join(self.directory, "%s.%d" % (self.name, self.lives))
        os.makedirs(life_dir)
        listen = ["--listen=127.0.0.1:%d" % self.port] if self.port else []
        self.server = harness.Hotfired(life_dir, ["--instance_name=" + self.name, "--require_routing_key", *listen])
        self.port = self.server.port

    def kill(self):
        self.server.kill()

    def log(self, life=None):
        path = os.path.join(self.directory, "%s.%d" % (self.name, life or self.lives), "hotfired.log")
        with open(path, errors="replace") as f:
            return f.read()


class Replay:
    """`hotfire replay` of the reference run as a background process."""

    def __init__(self, directory, run_id, address, recording=harness.RECORDING, speed=SPEED):
        self.run_id = run_id
        self.out_dir = os.path.join(directory, run_id)
        os.makedirs(self.out_dir)
        self._out = open(os.path.join(self.out_dir, "stdout.txt"), "w")
        self._err = open(os.path.join(self.out_dir, "stderr.txt"), "w")
        env = dict(os.environ, HOTFIRE_TOKEN=harness.token("demo", "writer"))
        self._process = subprocess.Popen(
            [harness.CLI, "replay", "--speed", str(speed), "--progress", "never", "--recording", recording,
             "--config", harness.CONFIG, "--run_id", run_id, "--out_dir", self.out_dir, "--server", address,
             "--give_up_s", "120"], stdout=self._out, stderr=self._err, env=env, preexec_fn=harness._die_with_parent)

    def wait(self, timeout_s):
        code = self._process.wait(timeout=timeout_s)
        self._out.close()
        self._err.close()
        return code

    def kill(self):
        if self._process.poll() is None:
            self._process.kill()
            self._process.wait()

    def stdout(self):
        with open(os.path.join(self.out_dir, "stdout.txt")) as f:
            return f.read()

    def stderr(self):
        with open(os.path.join(self.out_dir, "stderr.txt")) as f:
            return f.read()

    def instances(self):
        """The instances its sessions were created on, in order (from replay's own report)."""
        return re.findall(r"^session s-[0-9a-f-]+ for run \S+ \S+(?: again)? on \S+, instance (\S+)",
                          self.stderr(), re.M)


def read(path):
    with open(path, "rb") as f:
        return f.read()


class NginxScalingTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hotfire_scaling_")
        cls.instances = {name: Instance(cls.dir, name) for name in INSTANCES}
        upstreams = ["%s=127.0.0.1:%d" % (name, i.port) for name, i in cls.instances.items()]
        cls.nginx = Nginx(os.path.join(cls.dir, "nginx"), upstreams)
        # The control: the same routing with nginx's defaults for everything else.
        cls.control = Nginx(os.path.join(cls.dir, "nginx-defaults"), upstreams, shipped=False)
        detect = os.path.join(cls.dir, "detect")
        subprocess.run([harness.CLI, "detect", "--quiet", "--recording", harness.RECORDING, "--config",
                        harness.CONFIG, "--out_dir", detect], check=True, stdout=subprocess.DEVNULL)
        cls.detect_outputs = read(os.path.join(detect, "outputs.csv"))
        cls.detect_episodes = read(os.path.join(detect, "episodes.csv"))
        cls.viewer = hc.Client(cls.nginx.address, harness.token("demo", "writer"))

    @classmethod
    def tearDownClass(cls):
        cls.viewer.close()
        for nginx in (cls.nginx, cls.control):
            nginx.stop()
        for instance in cls.instances.values():
            instance.server.stop()

    def placement(self, run_ids):
        """Which instance the proxy routes each run id to now (GetServerInfo with the key)."""
        return {r: self.viewer.server_info(routing=(("x-hotfire-run-id", r),)).instance for r in run_ids}

    def assert_same_files_as_detect(self, replay):
        outputs = read(os.path.join(replay.out_dir, "outputs.csv"))
        self.assertEqual(len(outputs), len(self.detect_outputs), replay.run_id)
        self.assertTrue(outputs == self.detect_outputs, "%s: outputs.csv differs from detect's" % replay.run_id)
        self.assertEqual(read(os.path.join(replay.out_dir, "episodes.csv")), self.detect_episodes, replay.run_id)

    def test_thirty_runs_survive_an_instance_killed_and_returned(self):
        run_ids = ["run-%02d" % i for i in range(RUNS)]
        before = self.placement(run_ids)
        self.assertEqual(set(before.values()), set(INSTANCES), "30 runs hash onto all three instances")
        t0 = time.monotonic()
        replays = {r: Replay(self.dir, r, self.nginx.address) for r in run_ids}
        # The control: one run through nginx's defaults (1 MB body limit, 60 s timeouts).
        control = Replay(self.dir, "control-run", self.control.address)
        try:
            self._scenario(run_ids, before, replays, control, t0)
        finally:
            for replay in list(replays.values()) + [control]:
                replay.kill()

    def _scenario(self, run_ids, before, replays, control, t0):
        # Every run's session is created where the proxy routes its id.
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not all(r.instances() for r in replays.values()):
            time.sleep(0.5)
        for r, replay in replays.items():
            self.assertEqual(replay.instances()[:1], [before[r]], "%s: %s" % (r, replay.stderr()))

        # Mid-run (40 s in, 60 s before the runs end), kill the instance holding most runs.
        time.sleep(max(0.0, 40 - (time.monotonic() - t0)))
        victim = max(INSTANCES, key=lambda name: sum(1 for v in before.values() if v == name))
        moved = sorted(r for r in run_ids if before[r] == victim)
        stayed = sorted(r for r in run_ids if before[r] != victim)
        self.instances[victim].kill()
        killed_at = time.monotonic() - t0

        # While it is down: its run ids hash elsewhere, every other id where it was.
        time.sleep(2)
        during = self.placement(run_ids)
        for r in stayed:
            self.assertEqual(during[r], before[r], "consistent hashing moves only the dead instance's ids")
        for r in moved:
            self.assertNotEqual(during[r], victim)
        # New runs now: created on the others (short ones, at full speed).
        newcomers = {r: Replay(self.dir, r, self.nginx.address, speed=0) for r in ("new-%02d" % i for i in range(6))}
        for r, replay in newcomers.items():
            self.assertEqual(replay.wait(timeout_s=300), 0, "%s: %s" % (r, replay.stderr()))
            self.assertNotIn(victim, replay.instances())
            self.assert_same_files_as_detect(replay)

        # The instance returns (a new life on the same address) 20 s after it died.
        time.sleep(max(0.0, killed_at + 20 - (time.monotonic() - t0)))
        self.instances[victim].start()
        # nginx tries it again once its fail_timeout (10 s) has passed.
        deadline = time.monotonic() + 40
        after = self.placement(run_ids)
        while after != before and time.monotonic() < deadline:
            time.sleep(1)
            after = self.placement(run_ids)
        self.assertEqual(after, before, "what moved away moves back, and nothing else moves")

        # A restarted run is pinned to where it restarted; without the pin, its call would now
        # reach the returned instance and find the session lost.
        restarted = moved[0]
        session_instance = replays[restarted].instances()[-1]
        self.assertNotEqual(session_instance, victim)
        session_id = re.findall(r"^session (s-[0-9a-f-]+) for run", replays[restarted].stderr(), re.M)[-1]
        with self.assertRaises(hc.HotfireError) as lost:
            self.viewer._get(session_id, routing=(("x-hotfire-run-id", restarted),))
        self.assertTrue(lost.exception.session_lost, lost.exception)
        pinned = self.viewer._get(session_id, routing=(("x-hotfire-run-id", restarted),
                                                       ("x-hotfire-instance", session_instance)))
        self.assertEqual(pinned.instance, session_instance)

        # Everything ends well.
        for r, replay in replays.items():
            self.assertEqual(replay.wait(timeout_s=400), 0, "%s: %s" % (r, replay.stderr()))
        control_code = control.wait(timeout_s=400)
        elapsed = time.monotonic() - t0

        for r in stayed:  # undisturbed: one session, one stream, never broken, on one instance
            out, err = replays[r].stdout(), replays[r].stderr()
            self.assertEqual(replays[r].instances(), [before[r]], err)
            self.assertIn("1 attaches, 0 reconnects", out, r)
            self.assertNotIn("restarted", out, r)
        for r in moved:  # lost once, started again elsewhere, never lost again
            out, err = replays[r].stdout(), replays[r].stderr()
            self.assertEqual(len(replays[r].instances()), 2, err)
            self.assertEqual(replays[r].instances()[0], victim)
            self.assertNotEqual(replays[r].instances()[1], victim)
            self.assertIn("is lost", err)
            self.assertNotIn("NOT_FOUND", err)
            self.assertIn("run restarted 1 time from the recording", out, r)
        for replay in replays.values():
            self.assertIn("samples: 60000 processed", replay.stdout(), replay.run_id)
            self.assert_same_files_as_detect(replay)

        # Each session stayed on one instance: its stream attached there and nowhere else.
        attached = {}
        for name, instance in self.instances.items():
            for life in range(1, instance.lives + 1):
                for session_id in re.findall(r'"event":"stream_(?:attached|resumed)".*?"session":"(s-[0-9a-f-]+)"',
                                             instance.log(life)):
                    attached.setdefault(session_id, set()).add(name)
        for r, replay in replays.items():
            sessions = re.findall(r"^session (s-[0-9a-f-]+) for run", replay.stderr(), re.M)
            self.assertEqual(len(sessions), len(replay.instances()))
            for session_id, instance in zip(sessions, replay.instances()):
                self.assertEqual(attached.get(session_id), {instance}, "%s %s" % (r, session_id))

        # The control's stream was broken by nginx's default 1 MB limit on the request body
        # (the whole stream); through the shipped configuration nothing broke.
        self.assertIn("client intended to send too large", self.control.log())
        self.assertTrue(control_code != 0 or "0 reconnects" not in control.stdout(), control.stdout())
        self.assertNotIn("too large", self.nginx.log())
        sys.stderr.write("scaling: %d runs + 6 new + control in %.0f s; killed %s at %.0f s (%d runs moved: %s); "
                         "control through nginx's defaults: exit %d, %s, %d body-limit resets\n"
                         % (RUNS, elapsed, victim, killed_at, len(moved), " ".join(moved), control_code,
                            " ".join(re.findall(r"^stream: .*$", control.stdout(), re.M)),
                            self.control.log().count("too large")))


if __name__ == "__main__":
    unittest.main()
