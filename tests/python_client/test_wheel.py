"""The Python client's wheel (build/clients/python/dist) and its install in the tests' venv:
py.typed and the generated stubs inside the package's namespace, no top-level `hotfire` package,
metadata (name, version = CMake's PROJECT_VERSION, license, dependencies), and the package the
tests import is the installed one, not the source tree."""

import email.parser
import glob
import importlib.metadata
import os
import pickle
import subprocess
import sys
import unittest
import zipfile

import harness
from packaging.requirements import Requirement  # Debian's python3-packaging

import hotfire_client
from hotfire_client._stubs import session_service_pb2

WHEEL = os.environ.get("HOTFIRE_PYTHON_WHEEL", "")
VERSION = os.environ.get("HOTFIRE_PROJECT_VERSION", "")
PROTO_DIR = os.path.join(harness.SOURCE, "proto", "hotfire", "v1")
STUBS = "hotfire_client/_proto/hotfire/v1/"


class WheelContentsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not WHEEL or not VERSION:
            raise unittest.SkipTest("HOTFIRE_PYTHON_WHEEL and HOTFIRE_PROJECT_VERSION are set by ctest")
        with zipfile.ZipFile(WHEEL) as z:
            cls.names = z.namelist()
            cls.text = {n: z.read(n).decode("utf-8") for n in cls.names if not n.endswith("/")}
        cls.dist_info = "hotfire_client-%s.dist-info/" % VERSION

    def test_the_file_name_carries_the_project_version(self):
        self.assertEqual(os.path.basename(WHEEL), "hotfire_client-%s-py3-none-any.whl" % VERSION)

    def test_everything_lives_in_the_package_or_its_dist_info(self):
        outside = [n for n in self.names if not n.startswith(("hotfire_client/", self.dist_info))]
        self.assertEqual(outside, [])
        self.assertFalse(any(n.startswith("hotfire/") for n in self.names))
        self.assertEqual(self.text[self.dist_info + "top_level.txt"].split(), ["hotfire_client"])

    def test_py_typed_and_every_module_of_the_sources_are_in_it(self):
        self.assertIn("hotfire_client/py.typed", self.names)
        sources = os.path.join(harness.SOURCE, "clients", "python", "hotfire_client")
        for path in glob.glob(os.path.join(sources, "*.py")):
            name = "hotfire_client/" + os.path.basename(path)
            self.assertIn(name, self.names)
            with open(path, encoding="utf-8") as f:
                self.assertEqual(self.text[name], f.read(), name)
        self.assertEqual(self.text["hotfire_client/_version.py"].splitlines()[-1], '__version__ = "%s"' % VERSION)

    def test_each_proto_has_its_messages_types_and_grpc_stubs_inside_the_namespace(self):
        protos = sorted(os.path.basename(p)[:-len(".proto")] for p in glob.glob(os.path.join(PROTO_DIR, "*.proto")))
        self.assertIn("session_service", protos)
        for stem in protos:
            for suffix in ("_pb2.py", "_pb2.pyi", "_pb2_grpc.py"):
                self.assertIn(STUBS + stem + suffix, self.names)
        for package in ("hotfire_client/_proto/", "hotfire_client/_proto/hotfire/", STUBS):
            self.assertIn(package + "__init__.py", self.names)
        generated = [n for n in self.names if n.startswith(STUBS) and not n.endswith("__init__.py")]
        self.assertEqual(len(generated), 3 * len(protos))

    def test_no_generated_file_imports_a_top_level_hotfire_package(self):
        for name, text in self.text.items():
            if not name.endswith((".py", ".pyi")):
                continue
            for number, line in enumerate(text.splitlines(), start=1):
                words = line.split()
                if len(words) >= 2 and words[0] in ("from", "import"):
                    module = words[1].rstrip(",")
                    self.assertFalse(module == "hotfire" or module.startswith("hotfire."),
                                     "%s:%d: %s" % (name, number, line))
        grpc_stub = self.text[STUBS + "session_service_pb2_grpc.py"]
        self.assertIn("from hotfire_client._proto.hotfire.v1 import session_service_pb2 as", grpc_stub)

    def test_metadata_names_the_version_license_and_dependencies(self):
        metadata = email.parser.Parser().parsestr(self.text[self.dist_info + "METADATA"])
        self.assertEqual(metadata["Name"], "hotfire-client")
        self.assertEqual(metadata["Version"], VERSION)
        self.assertEqual(metadata["License"], "Apache-2.0")
        requires = {}
        for line in metadata.get_all("Requires-Dist"):
            r = Requirement(line)
            requires[r.name] = (sorted(str(s) for s in r.specifier), str(r.marker) if r.marker else "")
        self.assertEqual(requires, {"grpcio": ([">=1.51"], ""), "numpy": ([">=1.21"], ""),
                                    "protobuf": (["<5", ">=3.21"], ""), "pandas": ([">=1.3"], 'extra == "pandas"')})
        self.assertIn("pandas", metadata.get_all("Provides-Extra"))
        self.assertIn(self.dist_info + "LICENSE", self.names)


class InstalledPackageTest(unittest.TestCase):
    def test_the_tests_import_the_package_installed_in_a_venv(self):
        self.assertNotEqual(sys.prefix, sys.base_prefix, "not a virtual environment: %s" % sys.executable)
        installed = os.path.realpath(hotfire_client.__file__)
        self.assertTrue(installed.startswith(os.path.realpath(sys.prefix) + os.sep), installed)
        self.assertNotIn(os.path.join("clients", "python"), installed)
        self.assertEqual(importlib.metadata.version("hotfire-client"), VERSION or hotfire_client.__version__)
        self.assertEqual(hotfire_client.__version__, importlib.metadata.version("hotfire-client"))

    def test_no_top_level_hotfire_package_is_importable(self):
        with self.assertRaises(ModuleNotFoundError):
            __import__("hotfire")

    def test_the_stubs_keep_the_proto_names_and_pickle_by_their_new_module(self):
        # The descriptors are proto/'s own (the wire and reflection names do not move), the
        # Python modules are the package's: a message pickles through its namespaced module.
        self.assertEqual(session_service_pb2.DESCRIPTOR.name, "hotfire/v1/session_service.proto")
        self.assertEqual(session_service_pb2.DESCRIPTOR.services_by_name["SessionService"].full_name,
                         "hotfire.v1.SessionService")
        self.assertEqual(session_service_pb2.Attach.__module__, "hotfire_client._proto.hotfire.v1.session_service_pb2")
        attach = session_service_pb2.Attach(session_id="s-1", received_event_id=7)
        self.assertEqual(pickle.loads(pickle.dumps(attach)), attach)

    def test_the_source_tree_alone_says_to_install_the_wheel(self):
        # Run from clients/python, `import hotfire_client` finds the sources first, which have no stubs.
        result = subprocess.run([sys.executable, "-c", "import hotfire_client"], capture_output=True, text=True,
                                cwd=os.path.join(harness.SOURCE, "clients", "python"))
        self.assertNotEqual(result.returncode, 0)
        self.assertIn("this is the source tree, not the built package", result.stderr)
        self.assertIn("pip install --no-deps --no-index build/clients/python/dist/hotfire_client-*.whl", result.stderr)


if __name__ == "__main__":
    unittest.main()
