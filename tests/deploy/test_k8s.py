"""deploy/k8s/: the manifests are valid YAML (yamllint), hang together (selectors, port names,
probes, grace period against the drain timeout), and the ConfigMap's flag file starts a real
hotfired (a misspelt flag would crash every pod)."""

import glob
import os
import signal
import subprocess
import tempfile
import time
import unittest

import yaml

SOURCE = os.environ["HOTFIRE_SOURCE_DIR"]
HOTFIRED = os.environ["HOTFIRE_HOTFIRED_PATH"]
K8S = os.path.join(SOURCE, "deploy", "k8s")


def manifests():
    docs = {}
    for path in sorted(glob.glob(os.path.join(K8S, "*.yaml"))):
        with open(path) as f:
            for doc in yaml.safe_load_all(f):
                docs[(doc["kind"], doc["metadata"]["name"])] = doc
    return docs


class K8sManifestsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.docs = manifests()
        cls.sts = cls.docs[("StatefulSet", "hotfired")]
        cls.pod = cls.sts["spec"]["template"]
        cls.container = cls.pod["spec"]["containers"][0]
        cls.flags = cls.docs[("ConfigMap", "hotfired-flags")]["data"]["hotfired.flags"].split()

    def test_yamllint_passes_on_every_deploy_file(self):
        run = subprocess.run(["yamllint", "-c", os.path.join(SOURCE, "deploy", ".yamllint"), "-s", K8S,
                              os.path.join(SOURCE, "deploy", "prometheus")], capture_output=True, text=True)
        self.assertEqual(run.returncode, 0, run.stdout + run.stderr)

    def test_every_object_the_deployment_needs_is_there(self):
        kinds = {kind for kind, _ in self.docs}
        for kind in ("StatefulSet", "Service", "PodDisruptionBudget", "ConfigMap", "Secret", "ServiceMonitor",
                     "NetworkPolicy"):
            self.assertIn(kind, kinds)

    def test_selectors_match_the_pods_labels(self):
        labels = self.pod["metadata"]["labels"]
        selectors = [self.sts["spec"]["selector"]["matchLabels"],
                     self.docs[("Service", "hotfired")]["spec"]["selector"],
                     self.docs[("PodDisruptionBudget", "hotfired")]["spec"]["selector"]["matchLabels"],
                     self.docs[("NetworkPolicy", "hotfired")]["spec"]["podSelector"]["matchLabels"]]
        for selector in selectors:
            for key, value in selector.items():
                self.assertEqual(labels.get(key), value, selector)
        self.assertEqual(self.sts["spec"]["serviceName"], "hotfired")
        self.assertEqual(self.docs[("Service", "hotfired")]["spec"]["clusterIP"], "None")  # headless: per-pod names

    def test_service_and_servicemonitor_ports_name_container_ports(self):
        names = {p["name"]: p["containerPort"] for p in self.container["ports"]}
        for port in self.docs[("Service", "hotfired")]["spec"]["ports"]:
            self.assertIn(port["targetPort"], names)
            self.assertEqual(port["port"], names[port["targetPort"]])
        for endpoint in self.docs[("ServiceMonitor", "hotfired")]["spec"]["endpoints"]:
            self.assertIn(endpoint["port"], names)
        # The flags listen where the container ports say.
        self.assertIn("--listen=0.0.0.0:%d" % names["grpc"], self.flags)
        self.assertIn("--metrics_listen=0.0.0.0:%d" % names["metrics"], self.flags)

    def test_liveness_and_readiness_are_native_grpc_probes_on_different_services(self):
        live, ready = self.container["livenessProbe"]["grpc"], self.container["readinessProbe"]["grpc"]
        self.assertEqual(live["service"], "hotfire.liveness")
        self.assertEqual(ready["service"], "hotfire.v1.SessionService")
        self.assertEqual(live["port"], ready["port"])

    def test_the_grace_period_outlasts_the_drain_timeout(self):
        drain = next(f for f in self.flags if f.startswith("--drain_timeout_s="))
        self.assertGreater(self.pod["spec"]["terminationGracePeriodSeconds"], float(drain.split("=", 1)[1]))

    def test_memory_limit_holds_max_sessions_at_the_measured_size(self):
        # docs/service-performance.md: 2.4 MiB per full session (2,539,008 bytes).
        sessions = int(next(f for f in self.flags if f.startswith("--max_sessions=")).split("=")[1])
        limit = self.container["resources"]["limits"]["memory"]
        self.assertTrue(limit.endswith("Gi") or limit.endswith("Mi"), limit)
        limit_bytes = int(limit[:-2]) * (1 << 30 if limit.endswith("Gi") else 1 << 20)
        self.assertGreater(limit_bytes, sessions * 2539008 + (100 << 20))

    def test_the_data_dir_is_the_pods_own_writable_volume_claim(self):
        data_dir = next(f for f in self.flags if f.startswith("--data_dir=")).split("=", 1)[1]
        (mount,) = [m for m in self.container["volumeMounts"] if m["mountPath"] == data_dir]
        self.assertFalse(mount.get("readOnly", False), "the data directory is mounted read-only")
        # A claim per pod (not a volume of the pod template, which every pod would share or lose).
        self.assertNotIn(mount["name"], [v["name"] for v in self.pod["spec"].get("volumes", [])])
        (claim,) = [c for c in self.sts["spec"]["volumeClaimTemplates"] if c["metadata"]["name"] == mount["name"]]
        self.assertEqual(claim["spec"]["accessModes"], ["ReadWriteOnce"])
        storage = claim["spec"]["resources"]["requests"]["storage"]
        self.assertTrue(storage.endswith("Gi"), storage)
        archive_bytes = int(next(f for f in self.flags if f.startswith("--archive_max_bytes=")).split("=")[1])
        self.assertGreater(int(storage[:-2]) << 30, archive_bytes, "the archive's bound does not fit the claim")
        # The unprivileged user can write it: the pod's fsGroup is hotfired's group.
        self.assertEqual(self.pod["spec"]["securityContext"]["fsGroup"], 10001)
        self.assertIn("--fsync=batch", self.flags)

    def test_the_configmaps_flag_file_starts_a_real_hotfired(self):
        work = tempfile.mkdtemp(prefix="hotfire_k8s_flags_")
        flagfile = os.path.join(work, "hotfired.flags")
        with open(flagfile, "w") as f:
            f.write("\n".join(self.flags) + "\n")
        port_file = os.path.join(work, "port")
        # The file as the pod reads it, then what only this machine needs: loopback, free ports,
        # the example tenants instead of the Secret's mount (later flags win).
        data_dir = os.path.join(work, "data")
        os.mkdir(data_dir)
        proc = subprocess.Popen([HOTFIRED, "--flagfile=" + flagfile, "--listen=127.0.0.1:0",
                                 "--metrics_listen=127.0.0.1:0", "--port_file=" + port_file,
                                 "--data_dir=" + data_dir,
                                 "--tenants=" + os.path.join(SOURCE, "deploy", "tenants.example.json")],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            for _ in range(600):
                if proc.poll() is not None or (os.path.exists(port_file) and os.path.getsize(port_file) > 0):
                    break
                time.sleep(0.1)
            if proc.poll() is not None:  # read its log only once it has exited (read() waits for EOF)
                self.fail("hotfired exited with %d: %s" % (proc.returncode, proc.stdout.read()))
            with open(port_file) as f:
                self.assertGreater(int(f.read()), 0)
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                proc.wait(timeout=60)
            proc.stdout.close()


if __name__ == "__main__":
    unittest.main()
