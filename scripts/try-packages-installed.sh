#!/usr/bin/env bash
# Installs Hotfire's Debian packages on THIS machine for real and checks them as installed, then
# removes and purges them (docs/install.md). For a disposable Debian 12 machine or VM, as root:
# it changes the machine (apt install, the user `hotfire`, /etc/hotfire, /var/lib/hotfire), so it
# is a manual check, never part of the test suite (tests/packaging/ checks extracted packages).
#   scripts/try-packages-installed.sh [--packages out/packages] [--keep]
# With systemd as PID 1 it starts hotfired and the dashboard as units (enable --now), else it runs
# the installed programs as the user `hotfire` with the installed flag files. --keep leaves the
# packages installed (and the example tenants file in /etc/hotfire/tenants.json: loopback only).
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
packages="$here/out/packages"
keep=0
while (($#)); do
  case "$1" in
    --packages) packages="$2"; shift 2 ;;
    --keep) keep=1; shift ;;
    *) echo "try-packages-installed: unknown argument '$1' (known: --packages DIR, --keep)" >&2; exit 2 ;;
  esac
done
[[ $(id -u) -eq 0 ]] || { echo "try-packages-installed: run as root (it installs packages)" >&2; exit 1; }
debs=("$packages"/hotfire_*.deb "$packages"/hotfired_*.deb "$packages"/hotfire-dashboard_*.deb)
for deb in "${debs[@]}"; do
  [[ -f $deb ]] || { echo "try-packages-installed: no $deb: run scripts/build-packages.sh" >&2; exit 1; }
done

passed=0
pids=()  # programs this script started, stopped on any exit
trap 'for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done' EXIT
ok() { passed=$((passed + 1)); echo "try-packages-installed: ok: $*"; }
fail() { echo "try-packages-installed: FAILED: $*" >&2; exit 1; }
wait_for() { local n=$1; shift; for ((i = 0; i < n * 10; i++)); do "$@" >/dev/null 2>&1 && return 0; sleep 0.1; done; return 1; }

echo "try-packages-installed: apt-get install ${debs[*]}"
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${debs[@]}" >/dev/null

getent passwd hotfire >/dev/null || fail "no user hotfire after install"
[[ $(stat -c '%U:%G %a' /etc/hotfire/tls) == "root:hotfire 750" ]] || fail "/etc/hotfire/tls is $(stat -c '%U:%G %a' /etc/hotfire/tls)"
[[ $(stat -c '%U:%G %a' /var/lib/hotfire) == "hotfire:hotfire 750" ]] || fail "/var/lib/hotfire is $(stat -c '%U:%G %a' /var/lib/hotfire)"
for f in /usr/bin/hotfire /usr/bin/hotfired /usr/bin/hotfire-health-probe /usr/bin/hotfire-dashboard \
         /etc/hotfire/hotfired.flags /etc/hotfire/hotfire-dashboard.flags /lib/systemd/system/hotfired.service; do
  [[ -e $f ]] || fail "$f is missing after install"
done
ok "installed: user hotfire, /etc/hotfire/tls root:hotfire 0750, /var/lib/hotfire hotfire 0750, programs, flags, units"

if [[ ! -f /etc/hotfire/tenants.json ]]; then
  install -m 0640 -g hotfire /etc/hotfire/tenants.example.json /etc/hotfire/tenants.json
fi
probe() { hotfire-health-probe --addr 127.0.0.1:50051 --service hotfire.v1.SessionService; }
if [[ -d /run/systemd/system ]]; then
  systemctl enable --now hotfired hotfire-dashboard
  wait_for 30 probe || { journalctl -u hotfired -n 20 --no-pager >&2; fail "hotfired (systemd) does not answer"; }
  ok "systemctl enable --now: hotfired answers SERVING"
else
  echo "try-packages-installed: systemd is not PID 1 here: running the installed programs as user hotfire"
  setpriv --reuid=hotfire --regid=hotfire --init-groups /usr/bin/hotfired --flagfile=/etc/hotfire/hotfired.flags 2>/tmp/try-packages-hotfired.log &
  pids+=($!)
  wait_for 30 probe || { tail -5 /tmp/try-packages-hotfired.log >&2; fail "the installed hotfired does not answer"; }
  setpriv --reuid=hotfire --regid=hotfire --init-groups /usr/bin/hotfire-dashboard --flagfile=/etc/hotfire/hotfire-dashboard.flags 2>/tmp/try-packages-dashboard.log &
  pids+=($!)
  ok "the installed hotfired, run as hotfire with /etc/hotfire/hotfired.flags, answers SERVING"
fi
wait_for 30 curl -fsS http://127.0.0.1:8080/ || fail "the installed dashboard does not serve its page"
[[ $(curl -fsS http://127.0.0.1:8080/) == *uPlot* ]] || fail "the dashboard's page is not index.html"
ok "the installed dashboard serves its page on 127.0.0.1:8080"
[[ -f /var/lib/hotfire/archive.sqlite3 ]] || fail "no run archive in /var/lib/hotfire"
ok "hotfired keeps its state in /var/lib/hotfire (archive.sqlite3)"

if [[ -d /run/systemd/system ]]; then
  systemctl stop hotfire-dashboard hotfired
else
  for pid in "${pids[@]}"; do
    kill -TERM "$pid"
    code=0
    wait "$pid" || code=$?
    ((code == 0)) || fail "pid $pid exited $code after SIGTERM"
  done
  pids=()
fi
ok "stopped with SIGTERM, exit 0"

if ((keep)); then
  echo "try-packages-installed: $passed checks passed; packages kept (--keep)"
  exit 0
fi
rm -f /etc/hotfire/tenants.json
DEBIAN_FRONTEND=noninteractive apt-get purge -y -qq hotfire hotfired hotfire-dashboard >/dev/null
for f in /usr/bin/hotfired /etc/hotfire/hotfired.flags /lib/systemd/system/hotfired.service /etc/hotfire; do
  [[ ! -e $f ]] || fail "$f is still there after purge"
done
[[ -d /var/lib/hotfire ]] || fail "purge removed /var/lib/hotfire (the run archive must stay)"
ok "purged: programs, conffiles, units and /etc/hotfire gone; /var/lib/hotfire and the user kept"
echo "try-packages-installed: $passed checks passed"
