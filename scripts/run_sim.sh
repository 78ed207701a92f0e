#!/usr/bin/env bash
# The main job, from a fresh clone: set-up (idempotent), then the simulated pipeline with its report.
# Today: the math-core benchmark (control-law step time, kinematic closed loop mono vs stereo) and the
# node graph started by the launcher. Reports land in results/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${IBVS_VENV:-$ROOT/.venv}"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
eval "$("$VENV/bin/python" -m ibvs_common.ros_env --log-dir "$ROOT/ros2_ws/log/ros_run")"
"$VENV/bin/python" benchmarks/math_core.py --json results/math_core.json
"$VENV/bin/ibvs_launch" --profile sim_static --duration "${IBVS_RUN_SECONDS:-5}" "$@"
