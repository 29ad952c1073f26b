#!/usr/bin/env bash
# Idempotent set-up: creates .venv (Python 3.11, or 3.12) and installs the project editable
# with its test and report extras. Safe to run again; fails loudly with the reason.
set -euo pipefail
cd "$(dirname "$0")/.."

die() { echo "setup.sh: $*" >&2; exit 1; }

find_python() {
  for cand in python3.11 "$HOME/.pyenv/versions/3.11.7/bin/python3" \
              "$HOME/.pyenv/versions/3.12.1/bin/python3" python3.12 python3; do
    if command -v "$cand" >/dev/null 2>&1 || [[ -x "$cand" ]]; then
      if "$cand" -c 'import sys; sys.exit(0 if (3, 10) <= sys.version_info[:2] <= (3, 13) else 1)' 2>/dev/null; then
        echo "$cand"; return 0
      fi
    fi
  done
  return 1
}

if [[ ! -x .venv/bin/python ]]; then
  PY=$(find_python) || die "no Python 3.10-3.13 found (ROS 2 Jazzy wheels exist only for those)"
  echo "setup.sh: creating .venv with $("$PY" --version)"
  "$PY" -m venv .venv || die "could not create .venv with $PY (is the venv module installed?)"
fi

stamp=.venv/.setup-stamp
want=$(cat pyproject.toml | sha256sum | cut -d' ' -f1)
if [[ -f $stamp && $(cat "$stamp") == "$want" ]]; then
  echo "setup.sh: .venv is up to date"
  exit 0
fi

echo "setup.sh: installing dependencies into .venv (about a minute on a fresh machine)"
.venv/bin/python -m pip install --quiet --upgrade pip || die "pip upgrade failed (no access to PyPI?)"
.venv/bin/python -m pip install --quiet -e ".[test,report]" || die "pip install of the project failed (see above)"
.venv/bin/python -c "import rclpy, mujoco, pinocchio, osqp, filterpy, mcap, mcap_ros2" \
  || die "installed packages do not import (see the traceback above)"
echo "$want" > "$stamp"
echo "setup.sh: ready (.venv/bin/solo-launch --help)"
