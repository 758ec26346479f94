"""deploy/Dockerfile and deploy/container/, checked without building the image (that takes ~20
minutes: deploy/container/test-image.sh runs the real image). The runtime stage installs
Hotfire's own Debian packages made by cpack in the build stage (whose Depends
tests/packaging/test_packages.py checks against the programs' libraries), and the context
keeps every file their install rules read; the image declares its user, ports and health check; and the image's entrypoint and health
check scripts drive the real hotfired and hotfire-health-probe of this build the way they will
inside the container (defaults, then HOTFIRE_<FLAG> variables, then arguments)."""

import os
import re
import signal
import subprocess
import tempfile
import time
import unittest

from process_files import wait_for_file  # tests/support/

SOURCE = os.environ["HOTFIRE_SOURCE_DIR"]
HOTFIRED = os.environ["HOTFIRE_HOTFIRED_PATH"]
PROBE = os.path.join(os.path.dirname(HOTFIRED), "hotfire-health-probe")
DOCKERFILE = os.path.join(SOURCE, "deploy", "Dockerfile")
ENTRYPOINT = os.path.join(SOURCE, "deploy", "container", "entrypoint.sh")
HEALTHCHECK = os.path.join(SOURCE, "deploy", "container", "healthcheck.sh")
TENANTS = os.path.join(SOURCE, "deploy", "tenants.example.json")

def dockerfile_instructions():
    """The Dockerfile's instructions as (KEYWORD, text) with continuation lines joined."""
    with open(DOCKERFILE) as f:
        text = f.read()
    text = re.sub(r"\\\n", " ", text)
    instructions = []
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        keyword, _, rest = line.partition(" ")
        instructions.append((keyword.upper(), rest.strip()))
    return instructions


def stages():
    """The instructions of each stage (split at FROM), in order."""
    result = []
    for keyword, rest in dockerfile_instructions():
        if keyword == "FROM":
            result.append([])
        if result:
            result[-1].append((keyword, rest))
    return result


def runtime_packages():
    """The package names of the runtime stage's apt-get install."""
    for keyword, rest in stages()[-1]:
        if keyword == "RUN" and "apt-get install" in rest:
            words = rest.split("apt-get install", 1)[1].split("&&", 1)[0].split()
            return {w for w in words if not w.startswith("-")}
    return set()


class Process:
    """A program run in the background with its stderr in a file; ended by SIGTERM on exit."""

    def __init__(self, argv, env, tmp):
        self.log_path = os.path.join(tmp, "stderr.txt")
        self.log = open(self.log_path, "w")
        self.proc = subprocess.Popen(argv, env=env, stdout=self.log, stderr=self.log)

    def stderr(self):
        with open(self.log_path) as f:
            return f.read()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()
        return self.proc.returncode


class DockerfileTest(unittest.TestCase):
    def test_two_stages_on_debian_bookworm_and_the_build_stage_skips_tests_and_benchmarks(self):
        froms = [rest for keyword, rest in dockerfile_instructions() if keyword == "FROM"]
        self.assertEqual(len(froms), 2, froms)
        args = {rest.split("=", 1)[0]: rest.split("=", 1)[1] for keyword, rest in dockerfile_instructions()
                if keyword == "ARG" and "=" in rest}
        self.assertEqual(args["DEBIAN_IMAGE"], "docker.io/library/debian:bookworm")
        build = " ".join(rest for _, rest in stages()[0])
        with open(os.path.join(SOURCE, "CMakeLists.txt")) as f:
            cmake = f.read()
        for option in ("HOTFIRE_BUILD_TESTS", "HOTFIRE_BUILD_BENCHMARKS"):
            self.assertIn("option(%s " % option, cmake)
            self.assertIn("-D%s=OFF" % option, build)
        self.assertIn("install-deps.sh --build-only", build)

    def test_runtime_stage_runs_as_uid_10001_with_ports_health_check_and_entrypoint(self):
        runtime = stages()[-1]
        get = lambda key: [rest for keyword, rest in runtime if keyword == key]
        self.assertEqual(get("USER"), ["10001:10001"])
        self.assertIn("useradd --system --uid 10001", " ".join(get("RUN")))
        self.assertEqual(sorted(int(p) for p in " ".join(get("EXPOSE")).split()), [8080, 9464, 50051])
        self.assertEqual(len(get("HEALTHCHECK")), 1)
        self.assertIn("/usr/local/bin/hotfire-healthcheck", get("HEALTHCHECK")[0])
        self.assertEqual(get("ENTRYPOINT"), ['["/usr/local/bin/hotfire-entrypoint"]'])
        self.assertIn("rm -rf /var/lib/apt/lists/*", " ".join(get("RUN")))
        self.assertIn("--no-install-recommends", " ".join(get("RUN")))
        # The dashboard's HTTPS is nginx's (deploy/nginx/dashboard.conf): no libcrypto.so link for
        # civetweb's dlopen any more.
        self.assertNotIn("libcrypto.so", " ".join(get("RUN")))

    def test_runtime_stage_installs_the_three_debian_packages_the_build_stage_made(self):
        build = " ".join(rest for _, rest in stages()[0])
        self.assertIn("cpack -G DEB -B /packages", build)
        runtime = stages()[-1]
        self.assertIn(("COPY", "--from=build /packages/ /tmp/hotfire-packages/"), runtime)
        installed = runtime_packages()
        with open(os.path.join(SOURCE, "cmake", "HotfirePackaging.cmake")) as f:
            names = re.findall(r"^set\(CPACK_DEBIAN_\S+_PACKAGE_NAME (\S+)\)", f.read(), re.M)
        self.assertEqual(sorted(names), ["hotfire", "hotfire-dashboard", "hotfired"])
        for name in names:
            self.assertIn("/tmp/hotfire-packages/%s_*.deb" % name, installed)
        # No runtime library is named by hand any more: the packages' Depends (dpkg-shlibdeps,
        # checked against ldd in tests/packaging/test_packages.py) pull them.
        self.assertEqual(sorted(p for p in installed if not p.endswith(".deb")), ["ca-certificates"])
        # The user exists before the packages, so their postinst keeps uid 10001.
        run = " ".join(rest for keyword, rest in runtime if keyword == "RUN")
        self.assertLess(run.index("useradd --system --uid 10001"), run.index("apt-get install"))

    def test_ca_certificates_exists_in_debian(self):
        stats = subprocess.run(["apt-cache", "stats"], capture_output=True, text=True)
        if "Total package names" not in stats.stdout or re.search(r"Total package names: 0\b", stats.stdout):
            self.skipTest("apt has no package lists here (apt-get update)")
        policy = subprocess.run(["apt-cache", "policy", "ca-certificates"], capture_output=True, text=True).stdout
        self.assertRegex(policy, r"Candidate: (?!\(none\))\S+")

    def test_the_context_keeps_what_the_packages_install(self):
        """.dockerignore leaves out tests and most of deploy/; every file the install rules of
        cmake/HotfirePackaging.cmake read from the sources must still be in the context."""
        with open(os.path.join(SOURCE, ".dockerignore")) as f:
            rules = [line.strip() for line in f if line.strip() and not line.startswith("#")]
        def ignored(path):
            verdict = False
            for rule in rules:
                negate = rule.startswith("!")
                pattern = rule[1:] if negate else rule
                if path == pattern or path.startswith(pattern + "/") or (pattern == "*.md" and path.endswith(".md")):
                    verdict = not negate
            return verdict
        with open(os.path.join(SOURCE, "cmake", "HotfirePackaging.cmake")) as f:
            cmake = f.read()
        used = set(re.findall(r"\$\{PROJECT_SOURCE_DIR\}/([^\s)\\\"]+)", cmake))
        used |= {"deploy/" + p for p in re.findall(r"\$\{HOTFIRE_DEPLOY_DIR\}/([^\s)]+)", cmake)}
        # A path with a variable in it (deploy/debian/${script}.in): its folder.
        used = {os.path.dirname(p.split("${")[0] + "x") if "${" in p else p for p in used}
        used.discard("deploy")  # HOTFIRE_DEPLOY_DIR itself
        self.assertGreater(len(used), 10)
        for path in sorted(used):
            self.assertTrue(os.path.exists(os.path.join(SOURCE, path)), path)
            self.assertFalse(ignored(path), "%s is read by the install rules but left out by .dockerignore" % path)


class EntrypointTest(unittest.TestCase):
    """deploy/container/entrypoint.sh with this build's hotfired (HOTFIRED_BINARY)."""

    def start(self, tmp, extra_env, args):
        env = {k: v for k, v in os.environ.items() if not k.startswith("HOTFIRE_")}
        env.update({"HOTFIRED_BINARY": HOTFIRED, "HOTFIRE_TENANTS": TENANTS, "HOTFIRE_LISTEN": "127.0.0.1:0",
                    "HOTFIRE_METRICS_LISTEN": "", "HOTFIRE_PORT_FILE": os.path.join(tmp, "port")})
        env.update(extra_env)
        return Process(["bash", ENTRYPOINT] + args, env, tmp)

    def test_environment_sets_flags_arguments_win_and_token_and_healthcheck_variables_are_not_flags(self):
        with tempfile.TemporaryDirectory() as tmp:
            # HOTFIRE_LOG_LEVEL=error would hide the info-level `listening` line; the argument
            # --log_level=info comes later and wins. HOTFIRE_TOKEN and HOTFIRE_HEALTHCHECK_ADDR
            # name no hotfired flag: passed on, they would stop it with exit 1.
            server = self.start(tmp, {"HOTFIRE_LOG_LEVEL": "error", "HOTFIRE_TOKEN": "not-a-flag",
                                      "HOTFIRE_HEALTHCHECK_ADDR": "127.0.0.1:1"}, ["--log_level=info"])
            port = wait_for_file(os.path.join(tmp, "port"), server.proc)
            self.assertIsNotNone(port, server.stderr())
            self.assertNotEqual(int(port), 50051)  # HOTFIRE_LISTEN=127.0.0.1:0 overrode the default
            probe = subprocess.run([PROBE, "--addr", "127.0.0.1:" + port, "--service", "hotfire.liveness"],
                                   capture_output=True, text=True)
            self.assertEqual(probe.returncode, 0, probe.stdout)
            self.assertEqual(server.stop(), 0, server.stderr())
            listening = [line for line in server.stderr().splitlines() if '"event":"listening"' in line]
            self.assertEqual(len(listening), 1, server.stderr())
            self.assertIn('"address":"127.0.0.1:0"', listening[0])

    def test_a_variable_naming_no_flag_stops_hotfired_with_exit_2_naming_it_and_the_nearest_flag(self):
        with tempfile.TemporaryDirectory() as tmp:
            server = self.start(tmp, {"HOTFIRE_MAX_SESIONS": "3"}, [])
            server.proc.wait(timeout=60)
            self.assertEqual(server.stop(), 2)
            self.assertIn("unknown flag --max_sesions (did you mean --max_sessions?)", server.stderr())

    def test_healthcheck_finds_the_port_from_hotfire_listen_and_reports_unreachable_as_1(self):
        with tempfile.TemporaryDirectory() as tmp:
            server = self.start(tmp, {}, [])
            port = wait_for_file(os.path.join(tmp, "port"), server.proc)
            self.assertIsNotNone(port, server.stderr())
            base = {k: v for k, v in os.environ.items() if not k.startswith("HOTFIRE_")}
            base["HOTFIRE_HEALTHCHECK_PROBE"] = PROBE
            healthy = subprocess.run(["bash", HEALTHCHECK], capture_output=True, text=True,
                                     env=dict(base, HOTFIRE_LISTEN="0.0.0.0:" + port))
            self.assertEqual(healthy.returncode, 0, healthy.stdout + healthy.stderr)
            self.assertIn("SERVING: 127.0.0.1:%s" % port, healthy.stdout)
            self.assertEqual(server.stop(), 0, server.stderr())
            # Now nothing listens there: the probe says UNREACHABLE (its exit 2), the check 1.
            gone = subprocess.run(["bash", HEALTHCHECK], capture_output=True, text=True,
                                  env=dict(base, HOTFIRE_HEALTHCHECK_ADDR="127.0.0.1:" + port))
            self.assertEqual(gone.returncode, 1, gone.stdout + gone.stderr)
            self.assertTrue(gone.stdout.startswith("UNREACHABLE"), gone.stdout)


if __name__ == "__main__":
    unittest.main()
