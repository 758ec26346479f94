"""Hotfire's Debian packages (cmake/HotfirePackaging.cmake), built for real by cpack from this
build tree into a temporary folder, then checked as an operator would meet them:

- dpkg-deb -I/-c: the three packages, named with project(VERSION); the files each ships, none in
  two packages, owned by root; conffiles; maintainer scripts; Depends computed by
  dpkg-shlibdeps, checked against the `ldd` of the packaged programs mapped to Debian packages;
- the copyright files: Debian's machine-readable format, every license they cite spelled out,
  every library the programs load named;
- systemd-analyze verify on the packaged units, against the packages extracted into a root;
- the extracted programs run: hotfired with the packaged flag file (moved to loopback and a
  temporary data folder) answers the packaged health probe, the extracted dashboard serves the
  packaged page and uPlot (not the source tree's), the extracted CLI hashes a token;
- `cmake --install --prefix` into a temporary folder: the units and flag files name that
  prefix, and a second install keeps an edited flag file.
Nothing here changes the machine: packages are extracted, never installed (scripts/
install-packages-systemd.sh installs them for real, by hand)."""

import glob
import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
import unittest
import urllib.request

from process_files import wait_for_file  # tests/support/

SOURCE = os.environ["HOTFIRE_SOURCE_DIR"]
BUILD = os.environ["HOTFIRE_BUILD_DIR"]
CPACK = os.environ.get("HOTFIRE_CPACK", "cpack")
CMAKE = os.environ.get("HOTFIRE_CMAKE", "cmake")
TENANTS_TOKENS = os.path.join(SOURCE, "deploy", "tenants.example.tokens.txt")

PACKAGES = ("hotfire", "hotfired", "hotfire-dashboard")


def project_version():
    """project(... VERSION x.y.z ...) of the top-level CMakeLists.txt, read independently of CMake."""
    with open(os.path.join(SOURCE, "CMakeLists.txt")) as f:
        match = re.search(r"project\(\s*hotfire\s+VERSION\s+([0-9.]+)", f.read())
    return match.group(1)


def run(argv, **kwargs):
    return subprocess.run(argv, capture_output=True, text=True, check=True, **kwargs).stdout


def deb822(text):
    """Paragraphs of a deb822 file as lists of (field, value) with continuation lines joined."""
    paragraphs, fields = [], []
    for line in text.split("\n"):
        if not line.strip():
            if fields:
                paragraphs.append(fields)
            fields = []
        elif line[0] in " \t":
            fields[-1] = (fields[-1][0], fields[-1][1] + "\n" + line[1:])
        else:
            name, _, value = line.partition(":")
            fields.append((name, value.strip()))
    if fields:
        paragraphs.append(fields)
    return paragraphs


def owning_packages(paths):
    """{library path: its Debian package} through `dpkg -S`, trying the path, its real path and
    the real path without /usr (Debian 12 merged /lib into /usr/lib)."""
    candidates = {}
    for path in paths:
        real = os.path.realpath(path)
        for candidate in (path, real, re.sub(r"^/usr", "", real)):
            candidates.setdefault(candidate, set()).add(path)
    out = subprocess.run(["dpkg", "-S"] + sorted(candidates), capture_output=True, text=True).stdout
    owners = {}
    for line in out.splitlines():
        packages, _, found = line.rpartition(": ")
        for path in candidates.get(found, ()):
            owners[path] = packages.split(",")[0].split(":")[0].strip()
    return owners


def needed_libraries(program):
    """The libraries the program names itself (DT_NEEDED), as paths `ldd` resolves them to:
    what dpkg-shlibdeps turns into Depends (libraries those load are their packages' Depends)."""
    dynamic = run(["readelf", "-d", program])
    needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dynamic))
    paths = dict(re.findall(r"^\s*(\S+) => (/\S+)", run(["ldd", program]), re.M))
    return [paths[n] for n in sorted(needed)
            if n in paths and "/usr/lib/hotfire/" not in os.path.normpath(paths[n])]


def loaded_libraries(program):
    """The shared libraries `ldd` says the program loads (paths), without the dashboard's shim."""
    out = run(["ldd", program])
    return [p for p in re.findall(r"^\s*\S+ => (/\S+)", out, re.M) if "/usr/lib/hotfire/" not in os.path.normpath(p)]


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def adapt_flags(text, replacements):
    """The flag file with each flag named in `replacements` set to its value (None: dropped);
    every one of them must be in the file, uncommented, so a renamed flag fails here."""
    lines, seen = [], set()
    for line in text.splitlines():
        name = line.split("=", 1)[0] if line.startswith("--") else None
        if name in replacements:
            seen.add(name)
            if replacements[name] is not None:
                lines.append("%s=%s" % (name, replacements[name]))
        else:
            lines.append(line)
    missing = set(replacements) - seen
    if missing:
        raise AssertionError("the packaged flag file has no %s line" % sorted(missing))
    return "\n".join(lines) + "\n"


class PackagesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="hotfire-packages-")
        cls.out = os.path.join(cls.tmp, "packages")
        started = time.monotonic()
        cpack = subprocess.run([CPACK, "-G", "DEB", "-B", cls.out], cwd=BUILD, capture_output=True, text=True)
        cls.cpack_seconds = time.monotonic() - started
        if cpack.returncode != 0:
            shutil.rmtree(cls.tmp, ignore_errors=True)
            raise AssertionError("cpack failed:\n" + cpack.stdout + cpack.stderr)
        cls.arch = run(["dpkg", "--print-architecture"]).strip()
        cls.version = project_version()
        cls.debs = {p: os.path.join(cls.out, "%s_%s-1_%s.deb" % (p, cls.version, cls.arch)) for p in PACKAGES}
        cls.root = os.path.join(cls.tmp, "root")  # all three extracted, as apt would lay them out
        for deb in cls.debs.values():
            if os.path.exists(deb):
                run(["dpkg-deb", "-x", deb, cls.root])

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def contents(self, package):
        """{path: (mode string, owner)} of the package's files and folders, as dpkg-deb -c lists them."""
        entries = {}
        for line in run(["dpkg-deb", "-c", self.debs[package]]).splitlines():
            fields = line.split(None, 5)
            path = fields[5].split(" -> ")[0]
            entries[path[1:].rstrip("/") or "/"] = (fields[0], fields[1])
        return entries

    def field(self, package, name):
        return run(["dpkg-deb", "-f", self.debs[package], name]).strip()

    def control_file(self, package, name):
        return run(["dpkg-deb", "-I", self.debs[package], name])

    def test_cpack_makes_exactly_the_three_packages_named_with_the_project_version(self):
        made = sorted(os.path.basename(p) for p in glob.glob(os.path.join(self.out, "*.deb")))
        self.assertEqual(made, sorted(os.path.basename(p) for p in self.debs.values()))
        for package in PACKAGES:
            self.assertEqual(self.field(package, "Package"), package)
            self.assertEqual(self.field(package, "Version"), self.version + "-1")
            self.assertEqual(self.field(package, "Architecture"), self.arch)
            self.assertTrue(self.field(package, "Maintainer"))
            self.assertTrue(self.field(package, "Description"))
        print("cpack: %.1f s for the three packages; sizes %s" % (
            self.cpack_seconds, {p: os.path.getsize(d) for p, d in self.debs.items()}))

    def test_each_package_ships_what_a_bench_needs_and_no_file_is_in_two_packages(self):
        expected = {
            "hotfire": ["/usr/bin/hotfire", "/usr/share/doc/hotfire/copyright", "/usr/share/doc/hotfire/README.md",
                        "/usr/share/doc/hotfire/licenses.md"],
            "hotfired": ["/usr/bin/hotfired", "/usr/bin/hotfire-health-probe", "/lib/systemd/system/hotfired.service",
                         "/etc/hotfire/hotfired.flags", "/etc/hotfire/tenants.example.json",
                         "/usr/share/doc/hotfired/copyright", "/usr/share/doc/hotfired/install.md",
                         "/usr/share/doc/hotfired/operations.md", "/usr/share/doc/hotfired/examples/hotfire_rules.yml"],
            "hotfire-dashboard": ["/usr/bin/hotfire-dashboard",
                                  "/usr/share/hotfire/dashboard/index.html", "/usr/share/hotfire/dashboard/app.js",
                                  "/usr/share/hotfire/dashboard/style.css",
                                  "/usr/share/hotfire/dashboard/node_modules/uplot/dist/uPlot.iife.min.js",
                                  "/usr/share/hotfire/dashboard/node_modules/uplot/dist/uPlot.min.css",
                                  "/usr/share/hotfire/dashboard/node_modules/uplot/LICENSE",
                                  "/lib/systemd/system/hotfire-dashboard.service",
                                  "/etc/hotfire/hotfire-dashboard.flags", "/usr/share/doc/hotfire-dashboard/copyright",
                                  "/usr/share/doc/hotfire-dashboard/examples/nginx/dashboard.conf",
                                  "/usr/share/doc/hotfire-dashboard/examples/nginx/hotfire-dashboard-proxy.conf"],
        }
        owner_of = {}
        for package in PACKAGES:
            entries = self.contents(package)
            for path in expected[package]:
                self.assertIn(path, entries, "%s does not ship %s" % (package, path))
                self.assertTrue(entries[path][0].startswith("-"), "%s: %s is not a plain file" % (package, path))
            for path, (mode, owner) in entries.items():
                self.assertEqual(owner, "root/root", "%s: %s" % (package, path))
                if mode.startswith("-"):
                    self.assertNotIn(path, owner_of, "%s is in %s and %s" % (path, owner_of.get(path), package))
                    owner_of[path] = package
                    # Nothing under /usr/local, nothing writable by others, nothing set-uid.
                    self.assertFalse(path.startswith("/usr/local"), path)
                    self.assertNotIn(mode[8], "w", path)
                    self.assertNotIn("s", mode, path)
            for program in [p for p in expected[package] if "/bin/" in p]:
                self.assertEqual(entries[program][0], "-rwxr-xr-x", program)
        # Programs are stripped (CPACK_STRIP_FILES): no debug sections in the package.
        sections = run(["readelf", "-S", os.path.join(self.root, "usr/bin/hotfired")])
        self.assertNotIn(".debug_info", sections)

    def test_conffiles_are_the_files_of_etc_hotfire(self):
        expected = {"hotfire": None, "hotfired": ["/etc/hotfire/hotfired.flags", "/etc/hotfire/tenants.example.json"],
                    "hotfire-dashboard": ["/etc/hotfire/hotfire-dashboard.flags"]}
        for package, conffiles in expected.items():
            listing = run(["dpkg-deb", "-I", self.debs[package]])
            if conffiles is None:
                self.assertNotRegex(listing, r"\bconffiles\b")
                continue
            self.assertEqual(sorted(self.control_file(package, "conffiles").split()), sorted(conffiles))
            etc = sorted(p for p, (mode, _) in self.contents(package).items() if p.startswith("/etc/") and mode[0] == "-")
            self.assertEqual(etc, sorted(conffiles), "every file in /etc is a conffile")

    def test_maintainer_scripts_are_executable_shell_that_parses(self):
        for package in ("hotfired", "hotfire-dashboard"):
            listing = run(["dpkg-deb", "-I", self.debs[package]])
            for script in ("postinst", "prerm", "postrm"):
                self.assertRegex(listing, r"\n\s+\d+ bytes,\s+\d+ lines\s+\*\s+%s\s" % script,
                                 "%s: %s missing or not executable" % (package, script))
                text = self.control_file(package, script)
                self.assertTrue(text.startswith("#!/bin/sh\n"), text[:40])
                self.assertNotIn("@HOTFIRE_", text)
                with tempfile.NamedTemporaryFile("w", suffix=".sh") as f:
                    f.write(text)
                    f.flush()
                    parsed = subprocess.run(["sh", "-n", f.name], capture_output=True, text=True)
                    self.assertEqual(parsed.returncode, 0, parsed.stderr)
            postinst = self.control_file(package, "postinst")
            self.assertIn("useradd --system", postinst)
            self.assertIn("/etc/hotfire/tls", postinst)

    def test_depends_computed_by_dpkg_shlibdeps_names_the_package_of_every_library_a_program_links(self):
        programs = {"hotfire": ["usr/bin/hotfire"], "hotfired": ["usr/bin/hotfired", "usr/bin/hotfire-health-probe"],
                    "hotfire-dashboard": ["usr/bin/hotfire-dashboard"]}
        for package, paths in programs.items():
            depends = self.field(package, "Depends")
            names = {d.strip().split()[0] for d in depends.split(",")}
            # dpkg-shlibdeps writes versioned dependencies from the libraries' symbols files.
            self.assertRegex(depends, r"libc6 \(>= [0-9.]+\)", package)
            libraries = set()
            for path in paths:
                libraries.update(needed_libraries(os.path.join(self.root, path)))
            self.assertGreater(len(libraries), 5, package)
            owners = owning_packages(libraries)
            self.assertEqual(sorted(libraries - set(owners)), [], "%s: libraries no Debian package owns" % package)
            self.assertEqual(sorted(set(owners.values()) - names), [],
                             "%s: Depends (%s) lacks packages of linked libraries" % (package, depends))
        self.assertIn("passwd", {d.strip().split()[0] for d in self.field("hotfired", "Depends").split(",")})
        self.assertIn("libsqlite3-0", self.field("hotfired", "Depends"))
        self.assertIn("libcivetweb1", self.field("hotfire-dashboard", "Depends"))
        # HTTPS is nginx's in front of the dashboard (docs/dashboard.md): suggested, no shim shipped.
        self.assertIn("nginx", self.field("hotfire-dashboard", "Suggests"))
        self.assertFalse(os.path.exists(os.path.join(self.root, "usr/lib/hotfire/libssl.so")))

    def test_copyright_files_are_machine_readable_and_name_every_license_and_loaded_library(self):
        for package in PACKAGES:
            with open(os.path.join(self.root, "usr/share/doc", package, "copyright")) as f:
                text = f.read()
            self.assertNotIn("@HOTFIRE_", text)
            paragraphs = [dict(p) for p in deb822(text)]
            header = paragraphs[0]
            self.assertEqual(header["Format"], "https://www.debian.org/doc/packaging-manuals/copyright-format/1.0/")
            self.assertEqual(header["Upstream-Name"], "Hotfire")
            files = [p for p in paragraphs[1:] if "Files" in p]
            self.assertEqual(files[0]["Files"], "*")
            self.assertEqual(files[0]["License"], "Apache-2.0")
            cited = {p["License"].split("\n")[0] for p in files}
            spelled_out = {p["License"].split("\n")[0] for p in paragraphs[1:]
                           if "Files" not in p and "\n" in p.get("License", "")}
            self.assertEqual(sorted(cited - spelled_out), [], "%s: licenses cited but not spelled out" % package)
            # Every Debian package whose library the programs load is named (by package) in the header.
            libraries = set()
            for program in [n for n in self.contents(package) if n.startswith("/usr/bin/")]:
                libraries.update(loaded_libraries(os.path.join(self.root, program[1:])))
            self.assertGreater(len(libraries), 10, package)
            for library, owner in sorted(owning_packages(libraries).items()):
                self.assertIn(owner, header["Comment"], "%s: %s (%s) is loaded but not named in copyright" % (
                    package, os.path.basename(library), owner))
        with open(os.path.join(self.root, "usr/share/doc/hotfire-dashboard/copyright")) as f:
            dashboard = [dict(p) for p in deb822(f.read())]
        uplot = [p for p in dashboard if p.get("Files", "").startswith("usr/share/hotfire/dashboard/node_modules/uplot")]
        self.assertEqual(len(uplot), 1)
        self.assertEqual(uplot[0]["License"], "MIT")
        with open(os.path.join(self.root, "usr/share/hotfire/dashboard/node_modules/uplot/LICENSE")) as f:
            self.assertIn(uplot[0]["Copyright"], f.read())  # the holder uPlot's own LICENSE names
        with open(os.path.join(self.root, "usr/share/hotfire/dashboard/node_modules/uplot/package.json")) as f:
            shipped = json.load(f)
        self.assertEqual(shipped["license"], "MIT")
        self.assertIn("uPlot %s " % shipped["version"], uplot[0]["Comment"])  # the version shipped

    def verify_root(self, name):
        """The extracted packages plus what the units refer to on any Debian host and systemd-
        analyze looks up under --root: systemd's own units (sysinit.target, ...) and /bin/sh."""
        root = os.path.join(self.tmp, name)
        shutil.copytree(self.root, root, symlinks=True)
        shutil.copytree("/lib/systemd/system", os.path.join(root, "lib/systemd/system"), symlinks=True,
                        dirs_exist_ok=True, ignore=lambda d, names: [n for n in names if n.startswith("hotfire")])
        os.makedirs(os.path.join(root, "bin"), exist_ok=True)
        shutil.copy(os.path.realpath("/bin/sh"), os.path.join(root, "bin/sh"))
        return root

    def verify(self, root, unit):
        return subprocess.run(["/usr/bin/systemd-analyze", "verify", "--root=" + root, "/lib/systemd/system/" + unit],
                              capture_output=True, text=True)

    def test_systemd_analyze_verify_passes_on_the_packaged_units(self):
        root = self.verify_root("verify")
        for unit in ("hotfired.service", "hotfire-dashboard.service"):
            path = os.path.join(self.root, "lib/systemd/system", unit)
            with open(path) as f:
                text = f.read()
            # The programs and flag files the unit names exist in the packages, at those paths.
            exec_start = re.search(r"^ExecStart=(\S+) --flagfile=(\S+)$", text, re.M)
            self.assertIsNotNone(exec_start, text)
            self.assertTrue(os.access(os.path.join(self.root, exec_start.group(1)[1:]), os.X_OK), exec_start.group(1))
            self.assertTrue(os.path.isfile(os.path.join(self.root, exec_start.group(2)[1:])), exec_start.group(2))
            verify = self.verify(root, unit)
            self.assertEqual(verify.returncode, 0, verify.stdout + verify.stderr)
            # systemd's own exposure score of the sandbox (0 best, 10 worst; 1.5 when written).
            security = subprocess.run(["/usr/bin/systemd-analyze", "security", "--offline=yes", "--root=" + root,
                                       "/lib/systemd/system/" + unit], capture_output=True, text=True)
            score = re.search(r"Overall exposure level for %s: ([0-9.]+)" % re.escape(unit), security.stdout)
            self.assertIsNotNone(score, security.stdout + security.stderr)
            self.assertLessEqual(float(score.group(1)), 2.0, security.stdout)
            self.assertEqual(verify.stderr.strip(), "", "systemd-analyze verify %s warned" % unit)
            for hardening in ("NoNewPrivileges=yes", "ProtectSystem=strict", "ProtectHome=yes", "PrivateTmp=yes",
                              "PrivateDevices=yes", "CapabilityBoundingSet=\n", "SystemCallFilter=@system-service",
                              "MemoryDenyWriteExecute=yes", "LockPersonality=yes", "ProtectKernelTunables=yes",
                              "ProtectKernelModules=yes", "RestrictAddressFamilies=AF_INET AF_INET6 AF_UNIX",
                              "Restart=on-failure", "User=hotfire"):
                self.assertIn(hardening, text, unit)
        # A broken unit does fail the same check (the check can fail).
        broken = self.verify_root("broken")
        os.remove(os.path.join(broken, "usr/bin/hotfired"))
        verify = self.verify(broken, "hotfired.service")
        self.assertNotEqual(verify.returncode, 0, verify.stdout + verify.stderr)
        self.assertIn("/usr/bin/hotfired", verify.stderr)

    def test_hotfired_stop_timeout_outlasts_its_drain_timeout(self):
        with open(os.path.join(self.root, "lib/systemd/system/hotfired.service")) as f:
            unit = f.read()
        with open(os.path.join(self.root, "etc/hotfire/hotfired.flags")) as f:
            flags = f.read()
        drain = re.search(r"^--drain_timeout_s=(\d+)$", flags, re.M)
        stop_timeout = re.search(r"^TimeoutStopSec=(\d+)min$", unit, re.M)
        self.assertIsNotNone(drain)
        self.assertIsNotNone(stop_timeout)
        self.assertGreaterEqual(int(stop_timeout.group(1)) * 60, int(drain.group(1)) + 5 + 60)
        self.assertIn("StateDirectory=hotfire\n", unit)
        self.assertIn("--data_dir=/var/lib/hotfire\n", flags)  # the StateDirectory's path
        self.assertIn("--tenants=/etc/hotfire/tenants.json\n", flags)

    def test_extracted_hotfired_with_the_packaged_flags_answers_the_packaged_health_probe(self):
        with open(os.path.join(self.root, "etc/hotfire/hotfired.flags")) as f:
            packaged = f.read()
        work = tempfile.mkdtemp(dir=self.tmp)
        data = os.path.join(work, "data")
        os.mkdir(data)
        flags = os.path.join(work, "hotfired.flags")
        with open(flags, "w") as f:
            f.write(adapt_flags(packaged, {
                "--listen": "127.0.0.1:0", "--metrics_listen": "127.0.0.1:0",
                "--tenants": os.path.join(self.root, "etc/hotfire/tenants.example.json"), "--data_dir": data}))
            f.write("--port_file=%s\n--metrics_port_file=%s\n" % (os.path.join(work, "port"), os.path.join(work, "mport")))
        log = open(os.path.join(work, "stderr"), "w")
        proc = subprocess.Popen([os.path.join(self.root, "usr/bin/hotfired"), "--flagfile=" + flags],
                                stdout=log, stderr=log)
        try:
            port = wait_for_file(os.path.join(work, "port"), proc)
            with open(os.path.join(work, "stderr")) as f:
                self.assertIsNotNone(port, f.read())
            probe = subprocess.run([os.path.join(self.root, "usr/bin/hotfire-health-probe"), "--addr",
                                    "127.0.0.1:" + port, "--service", "hotfire.v1.SessionService"],
                                   capture_output=True, text=True)
            self.assertEqual(probe.returncode, 0, probe.stdout + probe.stderr)
            self.assertTrue(probe.stdout.startswith("SERVING"), probe.stdout)
            mport = wait_for_file(os.path.join(work, "mport"), proc)
            metrics = urllib.request.urlopen("http://127.0.0.1:%s/metrics" % mport, timeout=10).read().decode()
            self.assertIn("hotfire_", metrics)
            # The packaged --data_dir and --fsync are in force: the run archive is in the data folder.
            self.assertIn("archive.sqlite3", os.listdir(data))
            self.__class__.hotfired_port = port
            self.run_dashboard(port)
        finally:
            code = stop(proc)
            log.close()
        with open(os.path.join(work, "stderr")) as f:
            stderr = f.read()
        self.assertEqual(code, 0, stderr)
        self.assertIn('"event":"listening"', stderr)
        self.assertIn('"data_dir":"%s"' % data, stderr)

    def run_dashboard(self, hotfired_port):
        """The extracted dashboard with its packaged flags (loopback, a free port, this hotfired)
        serves the packaged page: a marker added to the extracted index.html is served, so the
        page comes from the package and not from the source tree compiled in as the fallback."""
        page_dir = os.path.join(self.root, "usr/share/hotfire/dashboard")
        with open(os.path.join(page_dir, "index.html"), "a") as f:
            f.write("<!-- extracted-package-marker -->\n")
        with open(os.path.join(self.root, "etc/hotfire/hotfire-dashboard.flags")) as f:
            packaged = f.read()
        work = tempfile.mkdtemp(dir=self.tmp)
        flags = os.path.join(work, "dashboard.flags")
        with open(flags, "w") as f:
            f.write(adapt_flags(packaged, {"--listen": "127.0.0.1:0", "--hotfired": "127.0.0.1:" + hotfired_port}))
            f.write("--port_file=%s\n" % os.path.join(work, "port"))
        log = open(os.path.join(work, "stderr"), "w")
        proc = subprocess.Popen([os.path.join(self.root, "usr/bin/hotfire-dashboard"), "--flagfile=" + flags],
                                stdout=log, stderr=log)
        try:
            port = wait_for_file(os.path.join(work, "port"), proc)
            with open(os.path.join(work, "stderr")) as f:
                self.assertIsNotNone(port, f.read())
            page = urllib.request.urlopen("http://127.0.0.1:%s/" % port, timeout=10).read().decode()
            self.assertIn("extracted-package-marker", page)
            uplot = urllib.request.urlopen("http://127.0.0.1:%s/vendor/uPlot.iife.min.js" % port, timeout=10).read()
            with open(os.path.join(page_dir, "node_modules/uplot/dist/uPlot.iife.min.js"), "rb") as f:
                self.assertEqual(uplot, f.read())
        finally:
            code = stop(proc)
            log.close()
        with open(os.path.join(work, "stderr")) as f:
            self.assertEqual(code, 0, f.read())

    def test_extracted_cli_hashes_a_token_as_sha256(self):
        token = "packaged-cli-token-42"
        out = subprocess.run([os.path.join(self.root, "usr/bin/hotfire"), "tenants", "hash-token"], input=token + "\n",
                             capture_output=True, text=True)
        self.assertEqual(out.returncode, 0, out.stderr)
        self.assertEqual(out.stdout.strip(), hashlib.sha256(token.encode()).hexdigest())


class CmakeInstallTest(unittest.TestCase):
    """`cmake --install` into a prefix of a temporary folder (the build's own configuration)."""

    def test_install_fills_in_the_prefix_and_keeps_an_edited_flag_file(self):
        with tempfile.TemporaryDirectory() as tmp:
            prefix = os.path.join(tmp, "opt", "hotfire")
            for component in PACKAGES:
                run([CMAKE, "--install", BUILD, "--prefix", prefix, "--component", component])
            for path in ("bin/hotfire", "bin/hotfired", "bin/hotfire-health-probe", "bin/hotfire-dashboard",
                         "share/hotfire/dashboard/index.html",
                         "lib/systemd/system/hotfired.service", "lib/systemd/system/hotfire-dashboard.service",
                         "etc/hotfire/hotfired.flags", "etc/hotfire/tenants.example.json",
                         "etc/hotfire/hotfire-dashboard.flags", "share/doc/hotfired/copyright"):
                self.assertTrue(os.path.exists(os.path.join(prefix, path)), path)
            with open(os.path.join(prefix, "lib/systemd/system/hotfired.service")) as f:
                unit = f.read()
            self.assertIn("ExecStart=%s/bin/hotfired --flagfile=%s/etc/hotfire/hotfired.flags\n" % (prefix, prefix), unit)
            flags_path = os.path.join(prefix, "etc/hotfire/hotfired.flags")
            with open(flags_path) as f:
                self.assertIn("--tenants=%s/etc/hotfire/tenants.json\n" % prefix, f.read())
            # An operator's edit survives the next install; the new file lands beside it.
            with open(flags_path, "a") as f:
                f.write("--max_sessions=7\n")
            run([CMAKE, "--install", BUILD, "--prefix", prefix, "--component", "hotfired"])
            with open(flags_path) as f:
                self.assertTrue(f.read().endswith("--max_sessions=7\n"))
            with open(flags_path + ".new") as f:
                self.assertNotIn("--max_sessions=7", f.read())


if __name__ == "__main__":
    unittest.main()
