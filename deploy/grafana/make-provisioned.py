#!/usr/bin/python3
"""Makes the file-provisioning variant of Hotfire's Grafana dashboard.

deploy/grafana/hotfire-dashboard.json is an *import* dashboard: its datasource is the input
`${DS_PROMETHEUS}`, which Grafana's import dialog asks for. File provisioning (deploy/compose.yaml
mounts deploy/grafana/provisioning/) never resolves such inputs, so a provisioned copy must name
the datasource by its fixed uid instead. This script writes that copy:

  * every string equal to `${<input>}` for a datasource input becomes the provisioned uid
    (deploy/grafana/provisioning/datasources/prometheus.yaml: uid `prometheus`);
  * the `__inputs` block is removed (nothing is left to ask for);
  * anything else `${...}` left over is an error, so a new input is not shipped unresolved.

Usage:
  deploy/grafana/make-provisioned.py            # rewrites hotfire-dashboard.provisioned.json
  deploy/grafana/make-provisioned.py --check    # exit 1 if the committed file differs
  deploy/grafana/make-provisioned.py --stdout   # prints the variant

tests/deploy/test_compose.py checks that the committed variant equals this script's output.
"""

import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.join(HERE, "hotfire-dashboard.json")
TARGET = os.path.join(HERE, "hotfire-dashboard.provisioned.json")
# The uid of the datasource in provisioning/datasources/prometheus.yaml.
DATASOURCE_UID = "prometheus"


def provisioned(dashboard, uid=DATASOURCE_UID):
    """The dashboard (a parsed import JSON) with its datasource inputs replaced by `uid`."""
    inputs = dashboard.get("__inputs", [])
    replacements = {}
    for item in inputs:
        if item.get("type") != "datasource" or item.get("pluginId") != "prometheus":
            raise ValueError("__inputs: %r is not a Prometheus datasource input; only those can be provisioned"
                             % item.get("name"))
        replacements["${%s}" % item["name"]] = uid

    def rewrite(value, where):
        if isinstance(value, dict):
            return {key: rewrite(item, "%s.%s" % (where, key)) for key, item in value.items()}
        if isinstance(value, list):
            return [rewrite(item, "%s[%d]" % (where, i)) for i, item in enumerate(value)]
        if isinstance(value, str):
            if value in replacements:
                return replacements[value]
            if "${" in value:
                raise ValueError("%s: %r is an input this script does not resolve" % (where, value))
        return value

    out = {key: value for key, value in dashboard.items() if key != "__inputs"}
    return rewrite(out, "$")


def render(dashboard):
    return json.dumps(dashboard, indent=2, ensure_ascii=False) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="exit 1 if the committed variant is not up to date")
    mode.add_argument("--stdout", action="store_true", help="print the variant instead of writing it")
    args = parser.parse_args()

    with open(SOURCE, encoding="utf-8") as f:
        text = render(provisioned(json.load(f)))
    if args.stdout:
        sys.stdout.write(text)
        return 0
    if args.check:
        with open(TARGET, encoding="utf-8") as f:
            if f.read() != text:
                print("%s is out of date: run %s" % (TARGET, sys.argv[0]), file=sys.stderr)
                return 1
        return 0
    with open(TARGET + ".tmp", "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(TARGET + ".tmp", TARGET)
    return 0


if __name__ == "__main__":
    sys.exit(main())
