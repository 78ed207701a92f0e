#!/usr/bin/env bash
# The whole test suite, from a fresh clone: set-up (idempotent), the lint (ruff, pinned; any finding fails),
# then pytest over every package. Arguments go to pytest: `-m unit` runs the pure tier alone (no ROS process),
# `-m ros` / `-m e2e` the tiers that start nodes / the whole pipeline.
# Every ROS process the tests start gets LOCALHOST discovery and this run's own ROS_DOMAIN_ID.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${IBVS_VENV:-$ROOT/.venv}"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
"$VENV/bin/ruff" check --quiet .
eval "$("$VENV/bin/python" -m ibvs_common.ros_env --log-dir "$ROOT/ros2_ws/log/ros_test")"
exec "$VENV/bin/python" -m pytest "$@"
