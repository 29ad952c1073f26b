#!/usr/bin/env bash
# Set everything up (scripts/setup.sh), then run the whole test suite: lint, unit, integration.
# Usage: scripts/test.sh [pytest args...]
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
export MUJOCO_GL="${MUJOCO_GL:-egl}"
echo "test.sh: ruff check"
.venv/bin/ruff check solo_gait solo_swing solo_mpc solo_estimator solo_sim_bridge solo_msgs_py tests
echo "test.sh: pytest"
.venv/bin/python -m pytest -q "$@"
