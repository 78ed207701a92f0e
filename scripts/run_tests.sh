#!/usr/bin/env bash
# The whole test suite, from a fresh clone: set-up (idempotent), then pytest over every package.
# Every ROS process the tests start gets LOCALHOST discovery and this run's own ROS_DOMAIN_ID.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${IBVS_VENV:-$ROOT/.venv}"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
eval "$("$VENV/bin/python" -m ibvs_common.ros_env --log-dir "$ROOT/ros2_ws/log/ros_test")"
exec "$VENV/bin/python" -m pytest "$@"
