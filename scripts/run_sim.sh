#!/usr/bin/env bash
# The main job, from a fresh clone: set-up (idempotent), then the simulated pipeline with its report.
# Today: the math-core benchmark (control-law step time, kinematic closed loop mono vs stereo), the
# simulator benchmark (physics, rendering, real-time factor, lockstep throughput over DDS), the vision
# benchmark (timing, accuracy against ground truth, calibration on OpenCV's samples) and the node graph
# started by the launcher (driver, stereo_camera and feature_tracker real; controller and predictor
# still placeholders).
# Reports land in results/.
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
"$VENV/bin/ibvs_launch" --profile sim_static --duration "${IBVS_RUN_SECONDS:-5}" "$@"
