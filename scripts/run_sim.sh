#!/usr/bin/env bash
# The main job, from a fresh clone: set-up (idempotent), then the simulated stereo-IBVS pick and place
# through the real node graph (six processes over DDS, lockstep sim, 640x480) and its summary:
# results/pick_and_place_stereo/report.json, results/summary.md and results/summary.png.
# A moving-part pick joins it once that task exists. The full benchmark suite is scripts/run_benchmarks.sh.
# Exit code: non-zero when the pick and place fails. Extra arguments go to ibvs_pick_place.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${IBVS_VENV:-$ROOT/.venv}"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
eval "$("$VENV/bin/python" -m ibvs_common.ros_env --log-dir "$ROOT/ros2_ws/log/ros_run")"
started=$(date +%s)
status=0
"$VENV/bin/ibvs_pick_place" --mode stereo --out results/pick_and_place_stereo "$@" || status=$?
"$VENV/bin/ibvs_summary" results/pick_and_place_stereo/report.json --out results/summary.md || status=1
echo "main job: $(( $(date +%s) - started )) s after set-up, exit code $status"
exit $status
