"""The Python client's TLS options against a real hotfired serving TLS with client certificates
(--tls_cert, --tls_key, --tls_client_ca): a CA, a server certificate for the name
"hotfired.test" and a client certificate, made with the openssl command for this test."""

import os
import subprocess
import tempfile
import unittest

import grpc
import harness

import hotfire_client as hc


def openssl(*args, cwd):
    subprocess.run(["openssl", *args], cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def make_certificates(d):
    openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", "2",
            "-subj", "/CN=hotfire test ca", cwd=d)
    for name, cn, san in (("server", "hotfired.test", "subjectAltName=DNS:hotfired.test"),
                          ("client", "bench-3", "extendedKeyUsage=clientAuth")):
        with open(os.path.join(d, name + ".ext"), "w") as f:
            f.write(san + "\n")
        openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", name + ".key", "-out", name + ".csr",
                "-subj", "/CN=" + cn, cwd=d)
        openssl("x509", "-req", "-in", name + ".csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
                "-out", name + ".pem", "-days", "2", "-extfile", name + ".ext", cwd=d)


class TlsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hotfire_pyclient_tls_")
        make_certificates(cls.dir)
        path = cls.path
        cls.server = harness.Hotfired(cls.dir, ["--tls_cert=" + path("server.pem"), "--tls_key=" + path("server.key"),
                                                "--tls_client_ca=" + path("ca.pem")])
        cls.token = harness.token("mascotte", "viewer")

    @classmethod
    def path(cls, name):
        return os.path.join(cls.dir, name)

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_a_client_certificate_and_the_server_name_override_get_in(self):
        tls = hc.TlsOptions(root_certificates=self.path("ca.pem"), certificate_chain=self.path("client.pem"),
                            private_key=self.path("client.key"), server_name_override="hotfired.test")
        with hc.Client(self.server.address, self.token, tls=tls) as client:
            info = client.server_info()
        self.assertEqual((info.tenant, info.role), ("mascotte", "viewer"))

    def test_pem_bytes_work_as_well_as_paths(self):
        def read(name):
            with open(self.path(name), "rb") as f:
                return f.read()
        tls = hc.TlsOptions(read("ca.pem"), read("client.pem"), read("client.key"), "hotfired.test")
        with hc.Client(self.server.address, self.token, tls=tls) as client:
            self.assertEqual(client.server_info().tenant, "mascotte")

    def test_without_a_client_certificate_the_server_refuses_the_connection(self):
        tls = hc.TlsOptions(root_certificates=self.path("ca.pem"), server_name_override="hotfired.test")
        with hc.Client(self.server.address, self.token, tls=tls, call_timeout_s=5) as client:
            with self.assertRaises(hc.HotfireError) as caught:
                client.server_info()
        self.assertEqual(caught.exception.code, grpc.StatusCode.UNAVAILABLE)

    def test_a_certificate_without_its_key_is_refused_before_connecting(self):
        with self.assertRaises(hc.HotfireError) as caught:
            hc.Client(self.server.address, self.token,
                      tls=hc.TlsOptions(self.path("ca.pem"), certificate_chain=self.path("client.pem")))
        self.assertEqual(caught.exception.code, grpc.StatusCode.INVALID_ARGUMENT)

    def test_a_missing_pem_file_is_not_found_naming_it(self):
        with self.assertRaises(hc.HotfireError) as caught:
            hc.Client(self.server.address, self.token, tls=hc.TlsOptions(self.path("nope.pem")))
        self.assertEqual(caught.exception.code, grpc.StatusCode.NOT_FOUND)
        self.assertIn("nope.pem", caught.exception.message)


if __name__ == "__main__":
    unittest.main()
