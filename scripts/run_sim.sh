#!/usr/bin/env bash
# The main job, from a fresh clone: set-up (idempotent), then two simulated stereo-IBVS pick and places
# through the real node graph (six processes over DDS, lockstep sim, 640x480): the static ArUco part, and the
# paper's round part caught on the conveyor with EKF prediction; and their summary:
# results/pick_and_place_{stereo,conveyor}/report.json, results/summary.md and results/summary.png.
# The full benchmark suite is scripts/run_benchmarks.sh.
# Exit code: non-zero when a pick and place fails. Extra arguments go to both ibvs_pick_place runs.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${IBVS_VENV:-$ROOT/.venv}"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
eval "$("$VENV/bin/python" -m ibvs_common.ros_env --log-dir "$ROOT/ros2_ws/log/ros_run")"
started=$(date +%s)
status=0
"$VENV/bin/ibvs_pick_place" --mode stereo --out results/pick_and_place_stereo "$@" || status=$?
"$VENV/bin/ibvs_pick_place" --mode stereo --scenario conveyor --estimator ekf --out results/pick_and_place_conveyor \
  "$@" || status=$?
"$VENV/bin/ibvs_summary" results/pick_and_place_stereo/report.json results/pick_and_place_conveyor/report.json \
  --out results/summary.md || status=1
echo "main job: $(( $(date +%s) - started )) s after set-up, exit code $status"
exit $status
