#!/usr/bin/env bash
# The main job, from a fresh clone: set-up (idempotent), then the simulated pipeline with its report.
# 1. benchmarks of the math core, the simulator, the vision front end and the estimators (JSON in results/);
# 2. the simulated stereo-IBVS pick and place through the real node graph (lockstep sim, 640x480),
#    then the same in mono mode, each with its report (results/pick_and_place_{stereo,mono}/report.json);
# 3. the paper's Table 1: five cases x five scenarios, one seed (results/table1/table1.md + figures);
# 4. the short fault suite (results/fault_suite/) and 100 randomized safety trials (results/safety_trials.json).
# Exit code: non-zero when the stereo pick and place fails (the other steps report their own failures).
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
"$VENV/bin/python" benchmarks/estimators.py --json results/estimators.json
"$VENV/bin/ibvs_table1" --seed 0 --duration 14 --out results/table1 || echo "(some Table 1 trials did not converge: see the report)"
"$VENV/bin/ibvs_fault_suite" --short --out results/fault_suite || echo "(a fault case did not recover: see the report)"
"$VENV/bin/ibvs_safety_trials" --trials 100 --json results/safety_trials.json || echo "(safety trials found a problem)"
exit $status
