#!/usr/bin/env bash
# Create or refresh the project's virtual environment from the project's own files, and print
# its path. Idempotent: does nothing else when requirements, constraints, package set-up and C
# sources are unchanged.
# Usage: venv="$(tools/bootstrap.sh)"     (prints on stderr only when it installs)
#   TRMS_STACK=pinned (default): constraints.txt's versions, Python 3.11 or 3.12, in .venv;
#   TRMS_STACK=lowest: constraints-lowest.txt's (the lowest supported of each dependency),
#                      Python 3.12, in .venv-lowest;
#   TRMS_VENV=DIR: that folder instead.
set -euo pipefail
# The repository's own path, through any symlink to it (a copy of the tree made of links, as the
# docs test makes): the venv's scripts name their interpreter by the path pip is run with.
root="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)"
case "${TRMS_STACK:-pinned}" in
  pinned) constraints=constraints.txt; versions="3.11 3.12"; default_venv=.venv ;;
  lowest) constraints=constraints-lowest.txt; versions="3.12"; default_venv=.venv-lowest ;;
  *) echo "bootstrap: error: TRMS_STACK=${TRMS_STACK}: expected pinned or lowest" >&2; exit 1 ;;
esac
venv="${TRMS_VENV:-$root/$default_venv}"
stamp="$venv/.trms-stamp"

# The packages' C sources count too: the editable install compiles them in place, once.
want=$(cd "$root" && cat requirements.txt "$constraints" src/*/setup.py src/*/setup.cfg \
       src/*/package.xml src/*/*/*.c | sha256sum | cut -d' ' -f1)
if [ -x "$venv/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  echo "$venv"
  exit 0
fi

# The first Python of a wanted version: on the PATH, else one that pyenv holds but has not
# made global.
py=""
for cand in $(for v in $versions; do echo "python$v"; done) python3 \
            "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.1[12]*/bin/python3.1[12]; do
  if command -v "$cand" >/dev/null 2>&1; then
    ver=$("$cand" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || true)
    case " $versions " in *" $ver "*) py="$cand"; break ;; esac
  fi
done
if [ -z "$py" ]; then
  echo "bootstrap: error: Python ${versions// / or } is required (the ROS 2 Jazzy wheels exist for 3.11 and 3.12)" >&2
  exit 1
fi

echo "bootstrap: setting up $venv with $py (first run takes a minute or two)" >&2
[ -x "$venv/bin/python" ] || "$py" -m venv "$venv"
log="$venv/bootstrap.log"
if ! "$venv/bin/python" -m pip install --disable-pip-version-check -q \
      -r "$root/requirements.txt" -c "$root/$constraints" >"$log" 2>&1; then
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
echo "$venv"
