"""deploy/nginx/ and its Kubernetes Deployment: the committed upstreams.conf is make-upstreams.py's
output for the StatefulSet's pods, the generator refuses bad input, the shipped nginx.conf
(TLS-terminating) runs in Debian's nginx in front of a real hotfired and answers a gRPC health
check over TLS, and the manifests agree with it (labels, mounts, names). The routing itself,
with three instances, is tests/scaling/test_nginx_scaling.py."""

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import unittest

import test_k8s  # its manifests(): every deploy/k8s document by (kind, name)

SOURCE = os.environ["HOTFIRE_SOURCE_DIR"]
HOTFIRED = os.environ["HOTFIRE_HOTFIRED_PATH"]
PROBE = os.environ["HOTFIRE_HEALTH_PROBE_PATH"]
NGINX_DIR = os.path.join(SOURCE, "deploy", "nginx")
MAKE = os.path.join(NGINX_DIR, "make-upstreams.py")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def make_upstreams(*arguments):
    return subprocess.run([sys.executable, MAKE, *arguments], capture_output=True, text=True)


class NginxConfigurationTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.docs = test_k8s.manifests()
        cls.sts = cls.docs[("StatefulSet", "hotfired")]
        cls.nginx = cls.docs[("Deployment", "hotfire-nginx")]
        grpc = [p for p in cls.sts["spec"]["template"]["spec"]["containers"][0]["ports"] if p["name"] == "grpc"][0]
        cls.pods = ["%s-%d" % (cls.sts["metadata"]["name"], i) for i in range(cls.sts["spec"]["replicas"])]
        cls.addresses = ["%s=%s.%s:%d" % (pod, pod, cls.sts["spec"]["serviceName"], grpc["containerPort"])
                         for pod in cls.pods]

    def test_the_committed_upstreams_are_the_generators_for_the_statefulsets_pods(self):
        run = make_upstreams(*self.addresses)
        self.assertEqual(run.returncode, 0, run.stderr)
        with open(os.path.join(NGINX_DIR, "upstreams.conf")) as f:
            self.assertEqual(f.read(), run.stdout)
        # hotfired's instance name is its host name, the pod's name: the map must use those.
        self.assertEqual(re.findall(r'^\s+"([^"]+)" hotfire_instance_', run.stdout, re.M), self.pods)
        self.assertEqual(run.stdout.count("backup;"), len(self.pods) * (len(self.pods) - 1))

    def test_the_generator_refuses_bad_instances_naming_them(self):
        for arguments, says in ((["a=h:1", "a=h:2"], "given twice"), (["a=h"], "'a=h'"), (["bad name=h:1"], "'bad name=h:1'"),
                                ([], "no instances"), (["a=h:1;"], "'a=h:1;'")):
            run = make_upstreams(*arguments)
            self.assertEqual(run.returncode, 2, arguments)
            self.assertIn(says, run.stderr, arguments)
            self.assertEqual(run.stdout, "")

    def test_the_nginx_deployment_is_the_one_the_networkpolicy_admits_and_mounts_what_nginx_conf_reads(self):
        policy = self.docs[("NetworkPolicy", "hotfired")]
        admitted = [rule["from"][0]["podSelector"]["matchLabels"] for rule in policy["spec"]["ingress"]
                    if any(p["port"] == 50051 for p in rule["ports"])]
        labels = self.nginx["spec"]["template"]["metadata"]["labels"]
        self.assertTrue(any(all(labels.get(k) == v for k, v in sel.items()) for sel in admitted), admitted)
        container = self.nginx["spec"]["template"]["spec"]["containers"][0]
        mounts = {m["name"]: m["mountPath"] for m in container["volumeMounts"]}
        with open(os.path.join(NGINX_DIR, "nginx.conf")) as f:
            conf = f.read()
        with open(os.path.join(NGINX_DIR, "Containerfile")) as f:
            containerfile = f.read()
        self.assertIn('"-c", "%s/nginx.conf"' % mounts["config"], containerfile)
        for path in re.findall(r"ssl_certificate(?:_key)? (\S+);", conf):
            self.assertEqual(os.path.dirname(path), mounts["tls"])
        for path in re.findall(r"(?:pid|_temp_path) (\S+);", conf):
            self.assertTrue(path.startswith(mounts["tmp"] + "/"), path)
        self.assertTrue(container["securityContext"]["readOnlyRootFilesystem"])

    def test_the_shipped_nginx_conf_terminates_tls_in_front_of_a_real_hotfired(self):
        work = tempfile.mkdtemp(prefix="hotfire_nginx_conf_")
        procs = []
        try:
            # Certificates: a CA and a server certificate for 127.0.0.1.
            tls = os.path.join(work, "tls")
            os.makedirs(tls)

            def openssl(*args):
                subprocess.run(["openssl", *args], check=True, capture_output=True, cwd=tls)
            openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.crt",
                    "-subj", "/CN=test CA", "-days", "2")
            openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "tls.key", "-out", "tls.csr", "-subj",
                    "/CN=127.0.0.1")
            with open(os.path.join(tls, "san.ext"), "w") as f:
                f.write("subjectAltName=IP:127.0.0.1\n")
            openssl("x509", "-req", "-in", "tls.csr", "-CA", "ca.crt", "-CAkey", "ca.key", "-CAcreateserial",
                    "-out", "tls.crt", "-days", "2", "-extfile", "san.ext")
            # One hotfired, named as the first pod.
            port_file = os.path.join(work, "hotfired.port")
            log = open(os.path.join(work, "hotfired.log"), "w")
            self.addCleanup(log.close)
            hotfired = subprocess.Popen([HOTFIRED, "--listen=127.0.0.1:0", "--metrics_listen=127.0.0.1:0",
                                         "--port_file=" + port_file, "--instance_name=" + self.pods[0],
                                         "--tenants=" + os.path.join(SOURCE, "deploy", "tenants.example.json")],
                                        stdout=log, stderr=subprocess.STDOUT)
            procs.append(hotfired)
            for _ in range(600):
                if os.path.exists(port_file) and os.path.getsize(port_file) > 0 or hotfired.poll() is not None:
                    break
                time.sleep(0.1)
            with open(port_file) as f:
                hotfired_port = int(f.read())
            # The shipped files, with only what this machine needs rewritten: the upstreams'
            # addresses (the generator, with the pods' names), the listen port, /tmp and the
            # certificate folder.
            conf_dir = os.path.join(work, "conf")
            os.makedirs(conf_dir)
            shutil.copy(os.path.join(NGINX_DIR, "hotfire-grpc.conf"), conf_dir)
            run = make_upstreams(*["%s=127.0.0.1:%d" % (pod, hotfired_port) for pod in self.pods])
            with open(os.path.join(conf_dir, "upstreams.conf"), "w") as f:
                f.write(run.stdout)
            port = free_port()
            with open(os.path.join(NGINX_DIR, "nginx.conf")) as f:
                conf = f.read()
            conf = re.sub(r"(?m)^(\s+)listen 50051 ", r"\g<1>listen 127.0.0.1:%d " % port, conf)
            conf = re.sub(r"(pid|_temp_path) /tmp/", r"\1 %s/" % work, conf)
            conf = conf.replace("/etc/nginx/hotfire-tls/", tls + "/")
            conf = conf.replace("error_log stderr warn;", "error_log %s/error.log info;" % work)
            self.assertEqual(conf.count(str(port)), 1, "the listen directive was found")
            with open(os.path.join(conf_dir, "nginx.conf"), "w") as f:
                f.write(conf)
            check = subprocess.run(["/usr/sbin/nginx", "-t", "-p", conf_dir, "-c", os.path.join(conf_dir, "nginx.conf")],
                                   capture_output=True, text=True)
            self.assertEqual(check.returncode, 0, check.stderr)
            nginx = subprocess.Popen(["/usr/sbin/nginx", "-p", conf_dir, "-c", os.path.join(conf_dir, "nginx.conf"),
                                      "-g", "daemon off;"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            procs.append(nginx)
            # grpc.health.v1 through nginx over TLS, verified against the CA; plaintext refused.
            probe = None
            for _ in range(100):
                probe = subprocess.run([PROBE, "--addr=127.0.0.1:%d" % port, "--service=hotfire.liveness",
                                        "--tls_ca=" + os.path.join(tls, "ca.crt"), "--timeout_s=5"],
                                       capture_output=True, text=True)
                if probe.returncode == 0:
                    break
                time.sleep(0.2)
            self.assertEqual(probe.returncode, 0, probe.stdout + probe.stderr)
            self.assertIn("SERVING", probe.stdout + probe.stderr)
            plain = subprocess.run([PROBE, "--addr=127.0.0.1:%d" % port, "--service=hotfire.liveness", "--timeout_s=3"],
                                   capture_output=True, text=True)
            self.assertEqual(plain.returncode, 2, plain.stdout + plain.stderr)
        finally:
            for p in reversed(procs):
                if p.poll() is None:
                    p.send_signal(signal.SIGTERM)
                    try:
                        p.wait(timeout=30)
                    except subprocess.TimeoutExpired:
                        p.kill()
                        p.wait()


if __name__ == "__main__":
    unittest.main()
