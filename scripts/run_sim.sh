#!/usr/bin/env bash
# The main job, from a fresh clone: set-up (idempotent), then the simulated pipeline with its report.
# 1. benchmarks of the math core, the simulator and the vision front end (figures + JSON in results/);
# 2. the simulated stereo-IBVS pick and place through the real node graph (lockstep sim, 640x480),
#    then the same in mono mode, each with its report (results/pick_and_place_{stereo,mono}/report.json).
# Exit code: non-zero when the stereo pick and place fails.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${IBVS_VENV:-$ROOT/.venv}"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
eval "$("$VENV/bin/python" -m ibvs_common.ros_env --log-dir "$ROOT/ros2_ws/log/ros_run")"
"$VENV/bin/python" benchmarks/math_core.py --json results/math_core.json
# (PyBullet's EGL plugin chatters on stdout; its lines are filtered out)
"$VENV/bin/python" benchmarks/simulator.py --json results/simulator.json --sim-seconds 1 --lockstep-seconds 4 2>&1 \
  | grep --line-buffered -vE "^(ven =|Vendor =|Version =|Renderer =|GL_|EGL device|Loaded EGL|Destroy EGL|pybullet build)"
"$VENV/bin/python" benchmarks/vision.py --json results/vision.json --frames 3 2>&1 | grep -v "^pybullet build"
status=0
"$VENV/bin/ibvs_pick_place" --mode stereo --out results/pick_and_place_stereo "$@" || status=$?
"$VENV/bin/ibvs_pick_place" --mode mono --out results/pick_and_place_mono "$@" || echo "(mono pick and place failed)"
exit $status
