#!/usr/bin/env bash
# Create or refresh the project's virtual environment (.venv) from the project's own files.
# Idempotent: does nothing when requirements, constraints, package set-up and C sources are
# unchanged.
# Usage: tools/bootstrap.sh            (sourced or run; prints only when it installs)
set -euo pipefail
# The repository's own path, through any symlink to it (a copy of the tree made of links, as the
# docs test makes): the venv's scripts name their interpreter by the path pip is run with.
root="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)"
venv="${TRMS_VENV:-$root/.venv}"
stamp="$venv/.trms-stamp"

# The packages' C sources count too: the editable install compiles them in place, once.
want=$(cd "$root" && cat requirements.txt constraints.txt src/*/setup.py src/*/setup.cfg \
       src/*/package.xml src/*/*/*.c | sha256sum | cut -d' ' -f1)
if [ -x "$venv/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi

py=""
for cand in python3.11 python3.12 python3; do
  if command -v "$cand" >/dev/null 2>&1; then
    ver=$("$cand" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || true)
    case "$ver" in 3.11|3.12) py="$cand"; break ;; esac
  fi
done
if [ -z "$py" ]; then
  echo "bootstrap: error: Python 3.11 or 3.12 is required (the ROS 2 Jazzy wheels exist for those)" >&2
  exit 1
fi

echo "bootstrap: setting up $venv with $py (first run takes a minute or two)" >&2
[ -x "$venv/bin/python" ] || "$py" -m venv "$venv"
log="$venv/bootstrap.log"
if ! "$venv/bin/python" -m pip install --disable-pip-version-check -q \
      -r "$root/requirements.txt" -c "$root/constraints.txt" >"$log" 2>&1; then
  tail -n 20 "$log" >&2
  echo "bootstrap: error: installing the pinned requirements failed (full log: $log)" >&2
  exit 1
fi
pkgs=()
for p in "$root"/src/trms_*; do pkgs+=(-e "$p"); done
if ! "$venv/bin/python" -m pip install --disable-pip-version-check -q --no-deps \
      "${pkgs[@]}" >>"$log" 2>&1; then
  tail -n 20 "$log" >&2
  echo "bootstrap: error: installing the project's packages failed (full log: $log)" >&2
  exit 1
fi
echo "$want" >"$stamp"
echo "bootstrap: ready" >&2
