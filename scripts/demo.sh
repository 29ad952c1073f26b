#!/usr/bin/env bash
# Set everything up (scripts/setup.sh), then run the demo scenario: Solo-12 under the whole
# ROS 2 graph, recorded to bags/, with the run summary printed and a report (metrics, plots,
# HTML page and an MP4 rendered with MuJoCo) written next to the recording.
# Usage: scripts/demo.sh [SCENARIO.yaml] [extra solo-launch args...]
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
scenario="${1:-scenarios/demo.yaml}"
shift || true
mkdir -p bags
name="$(basename "${scenario%.*}")-$(date +%Y%m%d-%H%M%S)"
.venv/bin/solo-launch --scenario "$scenario" --record "bags/$name.mcap" \
  --summary-json "bags/$name.summary.json" "$@"
.venv/bin/solo-report "bags/$name.mcap" --out "bags/$name-report" --scenario "$scenario"
echo "demo.sh: recording bags/$name.mcap (replay: .venv/bin/solo-replay bags/$name.mcap)"
echo "demo.sh: report bags/$name-report/report.html, video bags/$name-report/video.mp4"
