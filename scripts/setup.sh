#!/usr/bin/env bash
# Idempotent set-up: creates .venv (Python 3.11, or 3.12) and installs the project editable
# with its test and report extras. Safe to run again; fails loudly with the reason.
# Only hash-checked packages are installed: every dependency (and pip, setuptools, wheel) comes
# from requirements.lock with pip --require-hashes, then the project itself is installed with
# --no-deps and without build isolation, so nothing unpinned is downloaded. To change a
# dependency, edit pyproject.toml and run scripts/update-lock.sh (see docs/dependencies.md).
set -euo pipefail
cd "$(dirname "$0")/.."

die() { echo "setup.sh: $*" >&2; exit 1; }

LOCK=requirements.lock
[[ -f $LOCK ]] || die "$LOCK is missing (regenerate it with scripts/update-lock.sh)"

find_python() {
  for cand in python3.11 "$HOME/.pyenv/versions/3.11.7/bin/python3" \
              "$HOME/.pyenv/versions/3.12.1/bin/python3" python3.12 python3; do
    if command -v "$cand" >/dev/null 2>&1 || [[ -x "$cand" ]]; then
      if "$cand" -c 'import sys; sys.exit(0 if (3, 11) <= sys.version_info[:2] <= (3, 13) else 1)' 2>/dev/null; then
        echo "$cand"; return 0
      fi
    fi
  done
  return 1
}

if [[ ! -x .venv/bin/python ]]; then
  PY=$(find_python) || die "no Python 3.11-3.13 found (the pinned numpy needs 3.11+, ROS 2 Jazzy wheels stop at 3.13)"
  echo "setup.sh: creating .venv with $("$PY" --version)"
  "$PY" -m venv .venv || die "could not create .venv with $PY (is the venv module installed?)"
fi

# The stamp covers both inputs: editing pyproject.toml or the lock triggers a re-install.
stamp=.venv/.setup-stamp
want=$(cat pyproject.toml "$LOCK" | sha256sum | cut -d' ' -f1)
if [[ -f $stamp && $(cat "$stamp") == "$want" ]]; then
  echo "setup.sh: .venv is up to date"
  exit 0
fi

# Prints the lock entries (pin line, hash lines, comments) of the packages named as arguments.
lock_entries() {
  awk -v names="$*" '
    BEGIN { n = split(names, list, " "); for (i = 1; i <= n; i++) wanted[list[i]] = 1 }
    /^[A-Za-z0-9]/ { split($1, pin, "=="); keep = (pin[1] in wanted) }
    keep { print }' "$LOCK"
}

tools="pip setuptools wheel"
tools_req=$(lock_entries $tools)
[[ $(grep -c '^[A-Za-z0-9]' <<<"$tools_req") -eq 3 ]] \
  || die "$LOCK lacks a pin for one of: $tools (regenerate it with scripts/update-lock.sh)"

echo "setup.sh: installing dependencies into .venv (about a minute on a fresh machine)"
rm -f "$stamp"  # a run that fails half-way must not leave .venv looking up to date
# pip first, so the rest is installed by the locked pip; setuptools and wheel are needed by the
# no-isolation builds below (an isolated build would download unhashed build tools).
.venv/bin/python -m pip install --quiet --require-hashes --no-deps --only-binary :all: \
  -r <(echo "$tools_req") || die "pip upgrade failed (no access to PyPI?)"
.venv/bin/python -m pip install --quiet --require-hashes --no-build-isolation -r "$LOCK" \
  || die "pip install of $LOCK failed (see above: a hash mismatch means a download differs from
the locked file; a package without a pin means the lock is stale, run scripts/update-lock.sh)"
.venv/bin/python -m pip install --quiet --no-deps --no-build-isolation --check-build-dependencies \
  -e . || die "pip install of the project failed (see above)"
# Catches a stale lock: pyproject.toml asks for a version the lock does not pin.
problems=$(.venv/bin/python -m pip check) \
  || die "installed versions do not satisfy pyproject.toml (stale $LOCK? run scripts/update-lock.sh):
$problems"
.venv/bin/python -c "import rclpy, mujoco, pinocchio, osqp, filterpy, mcap, mcap_ros2" \
  || die "installed packages do not import (see the traceback above)"
echo "$want" > "$stamp"
echo "setup.sh: ready (.venv/bin/solo-launch --help)"
