#!/usr/bin/python3
"""Builds the wheel of the Python client (hotfire-client) offline; the CMake target
hotfire_python_wheel runs it (clients/python/CMakeLists.txt), and so can a person:

    /usr/bin/python3 clients/python/build_wheel.py --version 0.1.0 --stage build/clients/python/package \
        --dist build/clients/python/dist

Steps, all inside --stage (a build directory: the sources are never written to):
  1. a fresh copy of pyproject.toml, README.md, the repository's LICENSE and hotfire_client/
     (its modules and py.typed), plus hotfire_client/_version.py holding --version, which
     pyproject.toml reads (the version's one source is CMake's project(VERSION));
  2. protoc's messages (--python_out, --pyi_out) and gRPC's Python plugin (--grpc_python_out) for
     proto/hotfire/v1/*.proto into hotfire_client/_proto/, then every import of the generated
     top-level package `hotfire.v1` rewritten to `hotfire_client._proto.hotfire.v1` (and the module
     names the _pb2 files register), so that the wheel installs no top-level `hotfire` package;
  3. `python3 -m build --no-isolation --wheel` (setuptools and wheel from Debian: no download),
     into --dist, after removing older hotfire_client wheels there.
Exit status 1 with a message naming the step when any of them fails.
"""

import argparse
import glob
import os
import re
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
GENERATED_PACKAGE = "hotfire.v1"            # protoc's package path for proto/hotfire/v1/*.proto
NAMESPACE = "hotfire_client._proto"         # where the wheel puts it

# The two forms protoc 3.21 and grpc_python_plugin 1.51 write (checked below: no other remains).
_FROM_IMPORT = re.compile(r"^from hotfire\.v1 import ", re.MULTILINE)
_MODULE_NAME = re.compile(r"'hotfire\.v1\.(\w+_pb2)'")
_LEFTOVER = re.compile(r"^\s*(from|import)\s+hotfire(\.|\s|$)", re.MULTILINE)


def fail(step, message):
    sys.exit("build_wheel: %s: %s" % (step, message))


def copy_sources(stage, version, license_path):
    if os.path.isdir(stage):
        shutil.rmtree(stage)
    os.makedirs(stage)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(os.path.join(HERE, name), os.path.join(stage, name))
    if license_path:
        if not os.path.isfile(license_path):
            fail("sources", "--license %s is not a file" % license_path)
        shutil.copy2(license_path, os.path.join(stage, "LICENSE"))
    shutil.copytree(os.path.join(HERE, "hotfire_client"), os.path.join(stage, "hotfire_client"),
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "_proto", "_version.py"))
    if not re.fullmatch(r"\d+(\.\d+)*", version):
        fail("version", "'%s' is not a release version such as 0.1.0" % version)
    with open(os.path.join(stage, "hotfire_client", "_version.py"), "w", encoding="utf-8") as f:
        f.write('"""The package\'s version: CMake\'s project(VERSION), written by build_wheel.py."""\n\n'
                '__version__ = "%s"\n' % version)


def generate_stubs(stage, protoc, plugin, proto_dir):
    out = os.path.join(stage, "hotfire_client", "_proto")
    os.makedirs(out)
    protos = sorted(glob.glob(os.path.join(proto_dir, "hotfire", "v1", "*.proto")))
    if not protos:
        fail("stubs", "no .proto files in %s/hotfire/v1" % proto_dir)
    command = [protoc, "-I", proto_dir, "--python_out=" + out, "--pyi_out=" + out,
               "--grpc_python_out=" + out, "--plugin=protoc-gen-grpc_python=" + plugin, *protos]
    result = subprocess.run(command, stderr=subprocess.PIPE, text=True)
    if result.returncode != 0:
        fail("stubs", "%s exited %d: %s" % (protoc, result.returncode, result.stderr.strip()))
    for directory, doc in ((out, "The generated stubs of proto/, inside the package (build_wheel.py)."),
                           (os.path.join(out, "hotfire"), "proto/hotfire."),
                           (os.path.join(out, "hotfire", "v1"), "proto/hotfire/v1: hotfire.v1's messages and service.")):
        with open(os.path.join(directory, "__init__.py"), "w", encoding="utf-8") as f:
            f.write('"""%s"""\n' % doc)
    rewritten = 0
    for path in sorted(glob.glob(os.path.join(out, "hotfire", "v1", "*.py*"))):
        with open(path, encoding="utf-8") as f:
            text = f.read()
        new = _FROM_IMPORT.sub("from %s.%s import " % (NAMESPACE, GENERATED_PACKAGE), text)
        new = _MODULE_NAME.sub(r"'%s.%s.\1'" % (NAMESPACE, GENERATED_PACKAGE), new)
        leftover = _LEFTOVER.search(new)
        if leftover:
            line = new.count("\n", 0, leftover.start()) + 1
            fail("stubs", "%s:%d: an import of the top-level `hotfire` package this script does not "
                 "rewrite: %s" % (path, line, new[leftover.start():new.find("\n", leftover.start())].strip()))
        if new != text:
            rewritten += 1
            with open(path, "w", encoding="utf-8") as f:
                f.write(new)
    return len(protos), rewritten


def build(stage, dist):
    os.makedirs(dist, exist_ok=True)
    for old in glob.glob(os.path.join(dist, "hotfire_client-*.whl")):
        os.remove(old)
    result = subprocess.run([sys.executable, "-m", "build", "--no-isolation", "--wheel", "--outdir", dist, stage],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if result.returncode != 0:
        fail("wheel", "python3 -m build exited %d:\n%s" % (result.returncode, result.stdout[-4000:]))
    wheels = glob.glob(os.path.join(dist, "hotfire_client-*.whl"))
    if len(wheels) != 1:
        fail("wheel", "expected one hotfire_client wheel in %s, found %s" % (dist, wheels or "none"))
    return wheels[0]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--version", required=True, help="the project's version (CMake's PROJECT_VERSION)")
    p.add_argument("--stage", required=True, help="directory to assemble the package in (wiped first)")
    p.add_argument("--dist", required=True, help="directory the wheel is written to")
    p.add_argument("--protoc", default=shutil.which("protoc") or "protoc")
    p.add_argument("--grpc_python_plugin", default=shutil.which("grpc_python_plugin") or "grpc_python_plugin")
    p.add_argument("--proto_dir", default=os.path.join(REPO, "proto"))
    p.add_argument("--license", default=os.path.join(REPO, "LICENSE"), help="copied into the wheel ('' for none)")
    args = p.parse_args(argv)
    stage, dist = os.path.abspath(args.stage), os.path.abspath(args.dist)
    copy_sources(stage, args.version, args.license)
    protos, rewritten = generate_stubs(stage, args.protoc, args.grpc_python_plugin, args.proto_dir)
    wheel = build(stage, dist)
    print("build_wheel: %s (%d protos, %d generated files namespaced under %s)" % (wheel, protos, rewritten,
                                                                                   NAMESPACE))


if __name__ == "__main__":
    main()
