#!/usr/bin/env bash
# The full benchmark suite, from a fresh clone: set-up (idempotent), then the steps below. Several hours on 2
# cores: Table 1 alone is ~200 trials of ~30-50 s.
# 1. micro-benchmarks of the math core, the simulator, the vision front end, the estimators, the firmware
#    link, the cost growth and the nodes' message intake (JSON in results/);
# 2. the pick and place in stereo and in mono mode (results/pick_and_place_{stereo,mono}/);
# 3. the paper's Table 1: seven cases x five scenarios x five seeds, and the parallel vs verged table
#    (results/table1/table1.md + figures; the longest step);
# 4. the short fault suite (results/fault_suite/) and 100 randomized safety trials (results/safety_trials.json);
# 5. the fast-servo targets: static convergence, tracking, the fast verged figure-eight and the moving-part
#    pick of both parts over ten arrival phases, lockstep and realtime (results/servo_targets/servo_targets.json;
#    ~3 h: lockstep trials two at a time, then the realtime ones alone);
# 6. the latency breakdown: separate processes vs composed, lockstep and realtime, idle and with one core busy
#    (results/latency_breakdown.json);
# 7. the same loop against the tree of the day its latency targets were set (3be2603, 21.4 ms then), in one
#    run (results/latency_against_commit.json).
# Each step reports its own failures; the exit code is non-zero when any step failed.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${IBVS_VENV:-$ROOT/.venv}"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
eval "$("$VENV/bin/python" -m ibvs_common.ros_env --log-dir "$ROOT/ros2_ws/log/ros_bench")"
failed=()
step() { local name=$1; shift; "$@" || failed+=("$name"); }
step math_core "$VENV/bin/python" benchmarks/math_core.py --json results/math_core.json
# (PyBullet's EGL plugin chatters on stdout; its lines are filtered out)
step simulator bash -o pipefail -c "'$VENV/bin/python' benchmarks/simulator.py --json results/simulator.json \
  --sim-seconds 1 --lockstep-seconds 4 2>&1 | grep --line-buffered -vE \
  '^(ven =|Vendor =|Version =|Renderer =|GL_|EGL device|Loaded EGL|Destroy EGL|pybullet build)'"
step vision "$VENV/bin/python" benchmarks/vision.py --json results/vision.json --frames 3
step estimators "$VENV/bin/python" benchmarks/estimators.py --json results/estimators.json
step firmware_link "$VENV/bin/python" benchmarks/firmware_link.py --json results/firmware_link.json
step scaling "$VENV/bin/python" benchmarks/scaling.py --json results/scaling.json
step message_intake "$VENV/bin/python" benchmarks/message_intake.py --json results/message_intake.json
step pick_place_stereo "$VENV/bin/ibvs_pick_place" --mode stereo --out results/pick_and_place_stereo
step pick_place_mono "$VENV/bin/ibvs_pick_place" --mode mono --out results/pick_and_place_mono
step table1 "$VENV/bin/ibvs_table1" --out results/table1
step fault_suite "$VENV/bin/ibvs_fault_suite" --short --out results/fault_suite
step safety_trials "$VENV/bin/ibvs_safety_trials" --trials 100 --json results/safety_trials.json
step servo_targets "$VENV/bin/python" benchmarks/servo_targets.py --out results/servo_targets
step latency_breakdown "$VENV/bin/python" benchmarks/latency_breakdown.py --json results/latency_breakdown.json
step latency_against_commit "$VENV/bin/python" benchmarks/latency_against_commit.py --commit 3be2603 \
  --baseline-ms 21.4 --json results/latency_against_commit.json
if [ ${#failed[@]} -gt 0 ]; then
  echo "benchmarks: failed steps: ${failed[*]}"
  exit 1
fi
echo "benchmarks: all steps done"
