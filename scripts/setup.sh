#!/usr/bin/env bash
# Idempotent set-up on a fresh machine: venv, pinned dependencies, the workspace's packages
# (editable, so each node is a console script in the venv) and `colcon build --symlink-install`.
# Re-running does only what changed. Source it or run it; it prints the venv's path last.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${IBVS_VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
cd "$ROOT"

if [ ! -x "$VENV/bin/python" ]; then
  echo "setup: creating venv $VENV"
  "$PYTHON" -m venv "$VENV"
fi
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check -q)

deps_hash="$(cat requirements.txt constraints.txt | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$VENV/.ibvs-deps" 2>/dev/null)" != "$deps_hash" ]; then
  echo "setup: installing pinned dependencies (first run takes a few minutes)"
  "${PIP[@]}" install -r requirements.txt -c constraints.txt
  echo "$deps_hash" > "$VENV/.ibvs-deps"
fi

packages=(ros2_ws/src/*/package.xml)
pkg_hash="$(cat ros2_ws/src/*/setup.py ros2_ws/src/*/setup.cfg ros2_ws/src/*/package.xml | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$VENV/.ibvs-pkgs" 2>/dev/null)" != "$pkg_hash" ]; then
  echo "setup: installing the workspace packages into the venv (editable)"
  editables=()
  for xml in "${packages[@]}"; do editables+=(-e "$(dirname "$xml")"); done
  "${PIP[@]}" install --no-deps --no-build-isolation "${editables[@]}" > "$VENV/.ibvs-pip.log" 2>&1 \
    || { cat "$VENV/.ibvs-pip.log"; exit 1; }
  for xml in "${packages[@]}"; do
    # setup.cfg puts executables in <prefix>/lib/<package>/ (where `ros2 run` looks); link them into bin/
    pkg="$(basename "$(dirname "$xml")")"
    for exe in "$VENV/lib/$pkg"/*; do
      [ -f "$exe" ] && ln -sf "$exe" "$VENV/bin/$(basename "$exe")"
    done
  done
  echo "$pkg_hash" > "$VENV/.ibvs-pkgs"
fi

# The firmware toolchain (Debian packages): the AVR build, the simavr harness and the host-built core's tests.
firmware_packages=(gcc-avr avr-libc simavr libsimavr-dev libelf-dev)
missing=()
for package in "${firmware_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get > /dev/null; then
    echo "setup: installing the firmware toolchain (${missing[*]})"
    apt-get update -qq > /dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" > /dev/null
  else
    echo "setup: the firmware toolchain is missing (${missing[*]}): apt-get install them to build firmware/"
  fi
fi

echo "setup: colcon build --symlink-install"
(
  cd ros2_ws && mkdir -p log
  export PATH="$VENV/bin:$PATH"
  colcon --log-base log build --symlink-install --event-handlers console_cohesion- summary- status- \
    > log/colcon_build.out 2>&1 || { cat log/colcon_build.out; exit 1; }
)
echo "setup: ready ($VENV)"
