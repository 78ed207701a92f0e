#!/usr/bin/env bash
# The whole test suite, from a fresh clone: set-up (idempotent), the lint (ruff, pinned; any finding fails),
# then pytest over every package. Arguments go to pytest: `-m unit` runs the pure tier alone (no ROS process),
# `-m ros` / `-m e2e` the tiers that start nodes / the whole pipeline.
# The tests run in IBVS_TEST_WORKERS (default 2) pytest-xdist processes, one test file at a time each (a file's
# fixtures stay in one process); `-n 0` runs them in this process. Every ROS process the tests start gets
# LOCALHOST discovery and its worker's own ROS_DOMAIN_ID.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${IBVS_VENV:-$ROOT/.venv}"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
"$VENV/bin/ruff" check --quiet .
eval "$("$VENV/bin/python" -m ibvs_common.ros_env --log-dir "$ROOT/ros2_ws/log/ros_test")"
exec "$VENV/bin/python" -m pytest -n "${IBVS_TEST_WORKERS:-2}" --dist loadfile "$@"
