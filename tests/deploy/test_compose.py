"""deploy/compose.yaml and what it mounts: valid YAML (yamllint), services that hang together
(mounted files exist, ports on loopback, the scrape target, the dashboard's hotfired address and
the health check name real services, ports and flags), the hotfired and dashboard commands
accepted by the real binaries, the compose scrape file accepted by promtool, and the provisioned
Grafana dashboard resolved to the provisioned datasource and equal to its generator's output.
What needs a container engine is in deploy/compose/check.sh (docs/compose.md)."""

import importlib.util
import json
import os
import re
import shlex
import signal
import subprocess
import tempfile
import time
import unittest
import urllib.request

import yaml

SOURCE = os.environ["HOTFIRE_SOURCE_DIR"]
HOTFIRED = os.environ["HOTFIRE_HOTFIRED_PATH"]
DASHBOARD = os.environ.get("HOTFIRE_DASHBOARD_PATH", "")
PROBE = os.environ.get("HOTFIRE_HEALTH_PROBE_PATH") or os.path.join(os.path.dirname(HOTFIRED),
                                                                      "hotfire-health-probe")
DEPLOY = os.path.join(SOURCE, "deploy")
COMPOSE = os.path.join(DEPLOY, "compose.yaml")
GRAFANA = os.path.join(DEPLOY, "grafana")


def load_yaml(*parts):
    with open(os.path.join(*parts)) as f:
        return yaml.safe_load(f)


def with_defaults(text):
    """`${NAME:-default}` as Compose resolves it with NAME unset (the defaults are what ship)."""
    return re.sub(r"\$\{[A-Za-z_][A-Za-z0-9_]*:-([^}]*)\}", r"\1", text)


def flag_value(args, name):
    values = [a.split("=", 1)[1] for a in args if a.startswith("--%s=" % name)]
    if len(values) != 1:
        raise AssertionError("--%s given %d times in %s" % (name, len(values), args))
    return values[0]


def seconds(duration):
    """A Compose duration ('32m', '30m', '1h30m', '90s') in seconds."""
    total, units = 0, {"h": 3600, "m": 60, "s": 1}
    matched = re.findall(r"(\d+)([hms])", duration)
    if not matched or "".join(n + u for n, u in matched) != duration:
        raise AssertionError("not a duration: %r" % duration)
    for number, unit in matched:
        total += int(number) * units[unit]
    return total


def abseil_flags(source_file):
    with open(os.path.join(SOURCE, source_file)) as f:
        return set(re.findall(r"ABSL_FLAG\(\s*[\w:]+\s*,\s*(\w+)\s*,", f.read()))


def wait_for_file(proc, path, what):
    for _ in range(600):
        if proc.poll() is not None or (os.path.exists(path) and os.path.getsize(path) > 0):
            break
        time.sleep(0.1)
    if proc.poll() is not None:  # read its log only once it has exited (read() waits for EOF)
        raise AssertionError("%s exited with %d: %s" % (what, proc.returncode, proc.stdout.read()))
    with open(path) as f:
        return int(f.read())


def stop(proc):
    """SIGTERM, then the exit code (0 after a clean stop; a sanitizer's report makes it non-zero)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
    log = proc.stdout.read()
    proc.stdout.close()
    return proc.returncode, log


class ComposeFileTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        with open(COMPOSE) as f:
            cls.compose = yaml.safe_load(with_defaults(f.read()))
        cls.services = cls.compose["services"]
        cls.hotfired = cls.services["hotfired"]
        cls.flags = cls.hotfired["command"]

    def test_yamllint_passes_on_compose_and_provisioning_files(self):
        run = subprocess.run(["yamllint", "-c", os.path.join(DEPLOY, ".yamllint"), "-s", COMPOSE,
                              os.path.join(GRAFANA, "provisioning"),
                              os.path.join(DEPLOY, "prometheus", "prometheus.compose.yml")],
                             capture_output=True, text=True)
        self.assertEqual(run.returncode, 0, run.stdout + run.stderr)

    def test_it_runs_hotfired_the_dashboard_prometheus_and_grafana(self):
        self.assertEqual(set(self.services), {"hotfired", "dashboard", "prometheus", "grafana"})
        self.assertEqual(self.hotfired["image"], "localhost/hotfire:0.1.0")
        self.assertEqual(self.services["dashboard"]["image"], "localhost/hotfire:0.1.0")
        self.assertEqual(self.services["dashboard"]["entrypoint"], ["/usr/bin/hotfire-dashboard"])

    def test_images_are_pinned_and_prometheus_is_built_from_debians_package(self):
        for name, service in self.services.items():
            repository, _, tag = service["image"].rpartition(":")
            self.assertTrue(repository and "/" not in tag, "%s: %s has no tag" % (name, service["image"]))
            self.assertNotEqual(tag, "latest", name)
        self.assertTrue(self.services["grafana"]["image"].startswith("docker.io/grafana/grafana-oss:"))
        prometheus = self.services["prometheus"]
        build = prometheus["build"]
        with open(os.path.join(DEPLOY, build["context"], build["dockerfile"])) as f:
            containerfile = f.read()
        self.assertIn("FROM docker.io/library/debian:bookworm", containerfile)
        # The compose build argument is the Containerfile's default, and the tag is its upstream version.
        version = build["args"]["PROMETHEUS_VERSION"]
        self.assertIn("ARG PROMETHEUS_VERSION=%s\n" % version, containerfile)
        self.assertEqual(prometheus["image"], "localhost/hotfire-prometheus:" + version.split("+")[0])

    def test_every_bind_mount_source_is_a_file_in_the_repository(self):
        mounts = 0
        for name, service in self.services.items():
            for volume in service.get("volumes", []):
                if volume["type"] != "bind":
                    self.assertIn(volume["source"], self.compose["volumes"], name)
                    continue
                mounts += 1
                self.assertTrue(os.path.exists(os.path.join(DEPLOY, volume["source"])),
                                "%s mounts %s, which is not in deploy/" % (name, volume["source"]))
                self.assertTrue(volume.get("read_only"), "%s: %s is mounted writable" % (name, volume["target"]))
        self.assertEqual(mounts, 5)  # tenants, scrape file, rules, Grafana provisioning, dashboard

    def test_every_port_is_published_on_loopback_only(self):
        published = {}
        for name, service in self.services.items():
            for port in service.get("ports", []):
                address, host_port, container_port = port.split(":")
                self.assertEqual(address, "127.0.0.1", "%s publishes %s" % (name, port))
                published[name] = (int(host_port), int(container_port))
        self.assertEqual(published, {"hotfired": (50051, 50051), "dashboard": (8080, 8080),
                                     "prometheus": (9090, 9090), "grafana": (3000, 3000)})
        self.assertEqual(flag_value(self.flags, "listen"), "0.0.0.0:50051")
        self.assertEqual(flag_value(self.services["dashboard"]["command"], "listen"), "0.0.0.0:8080")

    def test_hotfired_runs_unprivileged_on_a_read_only_root(self):
        for name in ("hotfired", "dashboard"):
            service = self.services[name]
            self.assertEqual(service["user"], "10001:10001", name)
            self.assertTrue(service["read_only"], name)
            self.assertEqual(service["cap_drop"], ["ALL"], name)
            self.assertIn(service["restart"], ("unless-stopped", "always"), name)
        self.assertTrue(self.services["prometheus"]["read_only"])

    def test_hotfireds_data_dir_is_a_named_volume_that_survives_the_container(self):
        data_dir = next(f for f in self.hotfired["command"] if f.startswith("--data_dir=")).split("=", 1)[1]
        (mount,) = [v for v in self.hotfired["volumes"] if v["target"] == data_dir]
        self.assertEqual(mount["type"], "volume")
        self.assertIn(mount["source"], self.compose["volumes"])
        self.assertFalse(mount.get("read_only", False))
        with open(os.path.join(DEPLOY, "Dockerfile")) as f:
            self.assertIn("install -d -o 10001 -g 10001 -m 0750 %s" % data_dir, f.read(),
                          "the image must give the volume's mount point to hotfired's user")

    def test_hotfired_reads_the_mounted_tenants_file(self):
        tenants = flag_value(self.flags, "tenants")
        (mount,) = [v for v in self.hotfired["volumes"] if v["target"] == tenants]
        self.assertEqual(mount["source"], "./tenants.example.json")
        self.assertTrue(tenants.startswith("/etc/hotfire/tenants/"))

    def test_plaintext_tokens_are_accepted_from_the_compose_network(self):
        # Neither the dashboard container nor a published port reaches hotfired from loopback.
        self.assertIn("--allow_plaintext_tokens_from_any_peer", self.flags)
        self.assertFalse(any(f.startswith("--tls_") for f in self.flags))

    def test_the_stop_grace_period_outlasts_the_drain_timeout(self):
        drain = float(flag_value(self.flags, "drain_timeout_s"))  # hotfired's durations are seconds
        self.assertGreaterEqual(drain, 15 * 60)  # a firing's length, at least
        # gRPC's own stop takes up to 5 s after the drain.
        self.assertGreater(seconds(self.hotfired["stop_grace_period"]), drain + 5)
        self.assertEqual(self.hotfired.get("stop_signal", "SIGTERM"), "SIGTERM")

    def test_the_memory_limit_holds_max_sessions_at_the_measured_size(self):
        # docs/service-performance.md: 2.4 MiB per full session (2,539,008 bytes) at the default buffer.
        self.assertEqual(flag_value(self.flags, "replay_buffer_samples"), "10000")
        sessions = int(flag_value(self.flags, "max_sessions"))
        limit = self.hotfired["mem_limit"]
        units = {"g": 1 << 30, "m": 1 << 20}
        self.assertIn(limit[-1], units, limit)
        self.assertGreater(int(limit[:-1]) * units[limit[-1]], sessions * 2539008 + (100 << 20))

    def test_the_health_check_is_the_probes_liveness_check_on_hotfireds_port(self):
        kind, command = self.hotfired["healthcheck"]["test"]
        self.assertEqual(kind, "CMD-SHELL")
        # Docker reserves exit code 2 of a health command: the probe's 2 (unreachable) becomes 1.
        self.assertTrue(command.endswith(" || exit 1"), command)
        words = shlex.split(command[:-len(" || exit 1")])
        self.assertEqual(words[0], "hotfire-health-probe")
        options = dict(zip(words[1::2], words[2::2]))
        self.assertEqual(len(words), 1 + 2 * len(options))
        known = abseil_flags("server/health_probe_main.cc")
        for option in options:
            self.assertIn(option[2:], known, "%s is not a flag of hotfire-health-probe" % option)
        self.assertEqual(options["--service"], "hotfire.liveness")
        self.assertEqual(options["--addr"].rsplit(":", 1)[1], flag_value(self.flags, "listen").rsplit(":", 1)[1])

    def test_the_dashboard_watches_the_hotfired_service_on_its_grpc_port(self):
        dashboard = self.services["dashboard"]
        host, port = flag_value(dashboard["command"], "hotfired").split(":")
        self.assertIn(host, self.services)
        self.assertEqual(host, "hotfired")
        self.assertEqual(port, flag_value(self.flags, "listen").rsplit(":", 1)[1])
        self.assertEqual(flag_value(dashboard["command"], "web_root"), "/usr/share/hotfire/dashboard")
        self.assertEqual(dashboard["depends_on"]["hotfired"]["condition"], "service_healthy")
        known = abseil_flags("clients/dashboard/dashboard_main.cc")
        for flag in dashboard["command"]:
            self.assertIn(flag[2:].split("=")[0], known, "%s is not a flag of hotfire-dashboard" % flag)


class PrometheusComposeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        with open(COMPOSE) as f:
            cls.compose = yaml.safe_load(with_defaults(f.read()))
        cls.prometheus = cls.compose["services"]["prometheus"]
        cls.mounts = {v["target"]: v["source"] for v in cls.prometheus["volumes"] if v["type"] == "bind"}
        cls.config = load_yaml(DEPLOY, "prometheus", "prometheus.compose.yml")

    def test_promtool_accepts_the_compose_scrape_file_and_its_rules(self):
        run = subprocess.run(["promtool", "check", "config", "prometheus.compose.yml"],
                             cwd=os.path.join(DEPLOY, "prometheus"), capture_output=True, text=True)
        self.assertEqual(run.returncode, 0, run.stdout + run.stderr)
        self.assertIn("SUCCESS: 1 rule files found", run.stdout + run.stderr)

    def test_the_scrape_target_is_the_hotfired_service_and_its_metrics_port(self):
        (job,) = self.config["scrape_configs"]
        self.assertEqual(job["job_name"], "hotfired")  # hotfire_rules.yml's HotfireDown/HotfireAbsent use it
        (static,) = job["static_configs"]
        (target,) = static["targets"]
        host, port = target.split(":")
        self.assertIn(host, self.compose["services"])
        self.assertEqual(host, "hotfired")
        metrics_listen = flag_value(self.compose["services"]["hotfired"]["command"], "metrics_listen")
        self.assertEqual(metrics_listen, "0.0.0.0:" + port)

    def test_the_scrape_file_and_its_rules_are_mounted_where_prometheus_reads_them(self):
        with open(os.path.join(DEPLOY, "prometheus", "Containerfile")) as f:
            containerfile = f.read()
        self.assertIn('"--config.file=/etc/prometheus/prometheus.yml"', containerfile)
        self.assertEqual(self.mounts["/etc/prometheus/prometheus.yml"], "./prometheus/prometheus.compose.yml")
        for rule_file in self.config["rule_files"]:  # relative to the configuration file's folder
            self.assertEqual(self.mounts["/etc/prometheus/" + rule_file], "./prometheus/" + rule_file)
        (data,) = [v for v in self.prometheus["volumes"] if v["type"] == "volume"]
        self.assertIn('"--storage.tsdb.path=%s"' % data["target"], containerfile)

    def test_the_compose_scrape_file_differs_from_the_host_one_only_in_its_target(self):
        host = load_yaml(DEPLOY, "prometheus", "prometheus.yml")
        host["scrape_configs"][0]["static_configs"][0]["targets"] = ["hotfired:9464"]
        self.assertEqual(host, self.config)


class GrafanaProvisioningTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        with open(COMPOSE) as f:
            cls.grafana = yaml.safe_load(with_defaults(f.read()))["services"]["grafana"]
        cls.mounts = {v["source"]: v["target"] for v in cls.grafana["volumes"] if v["type"] == "bind"}
        (cls.datasource,) = load_yaml(GRAFANA, "provisioning", "datasources", "prometheus.yaml")["datasources"]
        with open(os.path.join(GRAFANA, "hotfire-dashboard.provisioned.json")) as f:
            cls.text = f.read()
        cls.dashboard = json.loads(cls.text)
        spec = importlib.util.spec_from_file_location("make_provisioned", os.path.join(GRAFANA, "make-provisioned.py"))
        cls.generator = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(cls.generator)

    def test_the_committed_variant_equals_the_generators_output(self):
        run = subprocess.run(["/usr/bin/python3", os.path.join(GRAFANA, "make-provisioned.py"), "--stdout"],
                             capture_output=True, text=True)
        self.assertEqual(run.returncode, 0, run.stderr)
        self.assertEqual(run.stdout, self.text, "run deploy/grafana/make-provisioned.py and commit its output")

    def test_the_variant_has_no_input_left(self):
        self.assertNotIn("${", self.text)
        self.assertNotIn("__inputs", self.dashboard)
        with open(os.path.join(GRAFANA, "hotfire-dashboard.json")) as f:
            self.assertIn("${DS_PROMETHEUS}", f.read())  # the import JSON keeps its input

    def test_every_panel_query_and_variable_uses_the_provisioned_datasource(self):
        self.assertEqual(self.datasource["type"], "prometheus")
        uid = self.datasource["uid"]
        self.assertEqual(self.generator.DATASOURCE_UID, uid)
        seen = []

        def walk(node):
            if isinstance(node, dict):
                if "datasource" in node:
                    seen.append(node["datasource"])
                for value in node.values():
                    walk(value)
            elif isinstance(node, list):
                for value in node:
                    walk(value)
        walk(self.dashboard)
        # Every panel but the rows, every query and the tenant variable name one.
        panels = [p for p in self.dashboard["panels"] if p["type"] != "row"]
        queries = sum(len(p["targets"]) for p in panels)
        self.assertEqual(len(seen), len(panels) + queries + len(self.dashboard["templating"]["list"]))
        for datasource in seen:
            self.assertEqual(datasource, {"type": "prometheus", "uid": uid})

    def test_the_generator_refuses_an_input_it_cannot_resolve(self):
        dashboard = {"__inputs": [{"name": "DS_PROMETHEUS", "type": "datasource", "pluginId": "prometheus"}],
                     "panels": [{"datasource": {"uid": "${DS_PROMETHEUS}"}, "title": "${DS_LOKI}"}]}
        with self.assertRaisesRegex(ValueError, r"\$\.panels\[0\]\.title.*DS_LOKI"):
            self.generator.provisioned(dashboard)
        loki = {"__inputs": [{"name": "DS_LOKI", "type": "datasource", "pluginId": "loki"}], "panels": []}
        with self.assertRaisesRegex(ValueError, "DS_LOKI"):
            self.generator.provisioned(loki)
        self.assertEqual(self.generator.provisioned({"__inputs": dashboard["__inputs"],
                                                     "panels": [{"datasource": {"uid": "${DS_PROMETHEUS}"}}]}),
                         {"panels": [{"datasource": {"uid": "prometheus"}}]})

    def test_grafana_loads_the_variant_from_where_compose_mounts_it(self):
        (provider,) = load_yaml(GRAFANA, "provisioning", "dashboards", "hotfire.yaml")["providers"]
        self.assertEqual(provider["type"], "file")
        target = self.mounts["./grafana/hotfire-dashboard.provisioned.json"]
        self.assertEqual(os.path.dirname(target), provider["options"]["path"])
        self.assertEqual(self.grafana["environment"]["GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH"], target)
        self.assertEqual(self.mounts["./grafana/provisioning"], "/etc/grafana/provisioning")
        self.assertNotIn("./grafana/hotfire-dashboard.json", self.mounts)  # the import JSON would not resolve

    def test_the_datasource_is_the_prometheus_service(self):
        self.assertEqual(self.datasource["url"], "http://prometheus:9090")
        self.assertTrue(self.datasource["isDefault"])


class RealBinariesTest(unittest.TestCase):
    """The compose commands as the containers run them, on this machine's binaries: only listen
    addresses (loopback, free ports), the service names and the image's paths are rewritten."""

    @classmethod
    def setUpClass(cls):
        with open(COMPOSE) as f:
            cls.compose = yaml.safe_load(with_defaults(f.read()))
        cls.work = tempfile.mkdtemp(prefix="hotfire_compose_")
        flags = [f for f in cls.compose["services"]["hotfired"]["command"]
                 if not f.startswith(("--listen=", "--metrics_listen=", "--tenants=", "--data_dir="))]
        data_dir = os.path.join(cls.work, "data")  # the named volume's stand-in
        os.mkdir(data_dir)
        port_file = os.path.join(cls.work, "grpc.port")
        metrics_port_file = os.path.join(cls.work, "metrics.port")
        cls.hotfired = subprocess.Popen(
            [HOTFIRED] + flags + ["--listen=127.0.0.1:0", "--metrics_listen=127.0.0.1:0", "--port_file=" + port_file,
                                  "--metrics_port_file=" + metrics_port_file, "--data_dir=" + data_dir,
                                  "--tenants=" + os.path.join(DEPLOY, "tenants.example.json")],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            cls.grpc_port = wait_for_file(cls.hotfired, port_file, "hotfired")
            cls.metrics_port = wait_for_file(cls.hotfired, metrics_port_file, "hotfired")
        except BaseException:
            stop(cls.hotfired)
            raise

    @classmethod
    def tearDownClass(cls):
        code, log = stop(cls.hotfired)
        if code != 0:
            raise AssertionError("hotfired exited with %d after SIGTERM: %s" % (code, log[-4000:]))

    def test_hotfireds_command_serves_grpc_and_metrics(self):
        self.assertGreater(self.grpc_port, 0)
        with urllib.request.urlopen("http://127.0.0.1:%d/metrics" % self.metrics_port, timeout=10) as answer:
            self.assertIn("\nhotfire_build_info{", answer.read().decode())

    def test_the_health_check_command_passes_against_it(self):
        _, command = self.compose["services"]["hotfired"]["healthcheck"]["test"]
        command = command.replace("hotfire-health-probe", shlex.quote(PROBE), 1)
        command = command.replace("127.0.0.1:50051", "127.0.0.1:%d" % self.grpc_port)
        run = subprocess.run(["/bin/sh", "-c", command], capture_output=True, text=True, timeout=30)
        self.assertEqual(run.returncode, 0, run.stdout + run.stderr)
        self.assertEqual(run.stdout.strip(), 'SERVING: 127.0.0.1:%d service "hotfire.liveness"' % self.grpc_port)

    def test_the_failing_health_check_exits_1_not_dockers_reserved_2(self):
        _, command = self.compose["services"]["hotfired"]["healthcheck"]["test"]
        command = command.replace("hotfire-health-probe", shlex.quote(PROBE), 1)
        command = command.replace("127.0.0.1:50051", "127.0.0.1:1")  # nothing listens there: UNREACHABLE
        run = subprocess.run(["/bin/sh", "-c", command], capture_output=True, text=True, timeout=30)
        self.assertEqual(run.returncode, 1, run.stdout + run.stderr)
        self.assertTrue(run.stdout.startswith("UNREACHABLE"), run.stdout)

    @unittest.skipUnless(DASHBOARD, "HOTFIRE_DASHBOARD_PATH is not set")
    def test_the_dashboards_command_serves_its_page(self):
        web_root = os.path.join(SOURCE, "clients", "dashboard", "web")
        args = []
        for flag in self.compose["services"]["dashboard"]["command"]:
            if flag.startswith("--listen="):
                flag = "--listen=127.0.0.1:0"
            elif flag.startswith("--hotfired="):
                flag = "--hotfired=127.0.0.1:%d" % self.grpc_port
            elif flag.startswith("--web_root="):
                flag = "--web_root=" + web_root
            args.append(flag)
        uplot = os.path.join(web_root, "node_modules", "uplot", "dist")
        if not os.path.isdir(uplot):  # npm ci not run here: the page's flags are what is checked
            uplot = os.path.join(self.work, "uplot")
            os.makedirs(uplot, exist_ok=True)
            for name in ("uPlot.iife.min.js", "uPlot.min.css"):
                with open(os.path.join(uplot, name), "w") as f:
                    f.write("/* stand-in */\n")
        port_file = os.path.join(self.work, "dashboard.port")
        proc = subprocess.Popen([DASHBOARD] + args + ["--port_file=" + port_file, "--uplot_dist=" + uplot],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            port = wait_for_file(proc, port_file, "hotfire-dashboard")
            with urllib.request.urlopen("http://127.0.0.1:%d/" % port, timeout=10) as answer:
                self.assertEqual(answer.status, 200)
                with open(os.path.join(web_root, "index.html")) as f:
                    self.assertEqual(answer.read().decode(), f.read())
        finally:
            code, log = stop(proc)
        self.assertEqual(code, 0, log[-4000:])


if __name__ == "__main__":
    unittest.main()
