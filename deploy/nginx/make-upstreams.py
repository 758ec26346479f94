#!/usr/bin/python3
"""Writes nginx's upstreams for Hotfire (upstreams.conf, included in `http {}`; docs/scaling.md).

Usage: make-upstreams.py NAME=HOST:PORT [NAME=HOST:PORT ...] > upstreams.conf

NAME is each hotfired's --instance_name (what its sessions report as Session.instance and clients
send back as x-hotfire-instance); HOST:PORT its stable address (a StatefulSet pod's DNS name, or a
fixed IP). Debian 12's nginx (1.22) resolves these names once, at start and on reload: keep them
stable and reload nginx (`nginx -s reload`) when an instance's address changes.

It writes:
  - hotfire_runs: every instance, chosen by consistent hashing of x-hotfire-run-id, so that all
    calls of a run meet on one instance and an instance leaving or joining moves only its share;
  - hotfire_instance_<NAME>: the instance NAME first, the others as backups (which answer
    "session lost" for its sessions if it is down);
  - the map from x-hotfire-instance to those upstreams ($hotfire_upstream; unknown names and no
    name: hotfire_runs).
"""

import re
import sys

_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,63}$")
_ADDRESS = re.compile(r"^[A-Za-z0-9_.:\[\]-]+:[0-9]{1,5}$")


def parse(arguments):
    instances = []
    for argument in arguments:
        name, sep, address = argument.partition("=")
        if not sep or not _NAME.match(name) or not _ADDRESS.match(address):
            raise ValueError("'%s': expected NAME=HOST:PORT with NAME in [A-Za-z0-9_.-]{1,63}" % argument)
        if any(name == n for n, _ in instances):
            raise ValueError("instance '%s' is given twice" % name)
        instances.append((name, address))
    if not instances:
        raise ValueError("no instances given")
    return instances


def render(instances):
    lines = ["# Written by deploy/nginx/make-upstreams.py %s; do not edit by hand." %
             " ".join("%s=%s" % i for i in instances), ""]
    lines += ["upstream hotfire_runs {",
              "    hash $http_x_hotfire_run_id consistent;"]
    lines += ["    server %s max_fails=1 fail_timeout=10s;" % address for _, address in instances]
    lines += ["}", ""]
    for name, address in instances:
        lines += ["upstream hotfire_instance_%s {" % name,
                  "    server %s max_fails=1 fail_timeout=10s;" % address]
        lines += ["    server %s backup;" % other for n, other in instances if n != name]
        lines += ["}", ""]
    lines += ["map $http_x_hotfire_instance $hotfire_upstream {",
              "    default hotfire_runs;"]
    lines += ['    "%s" hotfire_instance_%s;' % (name, name) for name, _ in instances]
    lines += ["}", ""]
    return "\n".join(lines)


def main(arguments):
    try:
        instances = parse(arguments)
    except ValueError as e:
        sys.stderr.write("make-upstreams.py: %s\n%s" % (e, __doc__))
        return 2
    sys.stdout.write(render(instances))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
