#!/usr/bin/env bash
# Clang's thread-safety analysis (-Wthread-safety) over the server's sources: the
# ABSL_GUARDED_BY / ABSL_EXCLUSIVE_LOCKS_REQUIRED annotations are checked, not just comments.
#
#   scripts/check-thread-safety.sh [BUILD_DIR]   (default: build)
#
# Reads BUILD_DIR/compile_commands.json (the top-level CMakeLists.txt exports it), takes every
# translation unit under server/, and re-runs its command with clang++-14 -fsyntax-only (no code
# generation: about two minutes on 2 cores), GCC's warning flags replaced by
# -Wthread-safety -Werror=thread-safety. Other clang warnings are printed but do not fail it.
# The generated protobuf headers must exist (build the server once first). Exit 0 when every
# file passes; else 1, with clang's diagnostics. Run as the ctest test "server.thread_safety".
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-$root/build}" && pwd)"
clang="${CLANG_CXX:-clang++-14}"
jobs="${JOBS:-$(nproc)}"
if ! command -v "$clang" >/dev/null; then
  echo "check-thread-safety: $clang not found (Debian: apt-get install clang-14)" >&2
  exit 1
fi
if [[ ! -f "$build/compile_commands.json" ]]; then
  echo "check-thread-safety: $build/compile_commands.json missing: configure with CMAKE_EXPORT_COMPILE_COMMANDS=ON" >&2
  exit 1
fi

# One NUL-separated shell command line per translation unit.
/usr/bin/python3 - "$build/compile_commands.json" "$root/server/" "$clang" > "$build/thread-safety-commands" <<'PY'
import json, shlex, sys
entries, prefix, clang = json.load(open(sys.argv[1])), sys.argv[2], sys.argv[3]
drop = {"-Wall", "-Wextra", "-Werror"}
count = 0
for e in entries:
    if not e["file"].startswith(prefix):
        continue
    args = e["arguments"] if "arguments" in e else shlex.split(e["command"])
    # ccache (a launcher) and the compiler itself give way to clang; -o and -c go (syntax only).
    if "ccache" in args[0].rsplit("/", 1)[-1]:
        args = args[1:]
    out, skip = [clang, "-fsyntax-only", "-Wthread-safety", "-Werror=thread-safety"], False
    for a in args[1:]:
        if skip:
            skip = False
            continue
        if a in ("-o", "-c"):
            skip = a == "-o"
            continue
        if a in drop:
            continue
        out.append(a)
    sys.stdout.write("cd " + shlex.quote(e["directory"]) + " && " + " ".join(shlex.quote(a) for a in out) + "\0")
    count += 1
if count == 0:
    sys.exit("check-thread-safety: no translation unit under " + prefix + " in " + sys.argv[1])
PY
files=$(tr -cd '\0' < "$build/thread-safety-commands" | wc -c)
echo "check-thread-safety: $files translation units under server/ with $clang -Wthread-safety ($jobs at a time)"
if xargs -0 -P "$jobs" -n 1 bash -c < "$build/thread-safety-commands"; then
  echo "check-thread-safety: OK"
else
  echo "check-thread-safety: FAILED (diagnostics above)" >&2
  exit 1
fi
