#!/usr/bin/env bash
# Idempotent setup: .venv with pinned requirements, then colcon build of ros_ws.
# A second run with nothing changed skips both steps and finishes in seconds.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PYTHON_BIN="${PYTHON:-python3.11}"
REQ_STAMP="$VENV/.requirements.sha256"
BUILD_STAMP="$ROOT/ros_ws/install/.build-inputs.sha256"

say() { echo "[setup] $*"; }
die() { echo "[setup] ERROR: $*" >&2; exit 1; }

hash_of() { sha256sum "$@" | sha256sum | cut -d' ' -f1; }

if [[ "${ROS_DISTRO:-}" == "jazzy" ]]; then
    say "ROS 2 Jazzy is sourced (ROS_DISTRO=jazzy): using it instead of the PyPI ROS wheels"
    REQUIREMENTS="$(mktemp)"
    grep -v '^ros-' "$ROOT/requirements.txt" > "$REQUIREMENTS"
    VENV_FLAGS=(--system-site-packages)
else
    REQUIREMENTS="$ROOT/requirements.txt"
    VENV_FLAGS=()
fi

if [[ ! -x "$VENV/bin/python" ]]; then
    command -v "$PYTHON_BIN" >/dev/null || die "$PYTHON_BIN not found (ROS 2 Jazzy wheels need Python 3.11)"
    version="$("$PYTHON_BIN" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
    [[ "$version" == "3.11" ]] || die "$PYTHON_BIN is Python $version; Python 3.11 is required"
    say "creating $VENV with $PYTHON_BIN"
    "$PYTHON_BIN" -m venv "${VENV_FLAGS[@]}" "$VENV"
fi

wanted="$(hash_of "$REQUIREMENTS")"
if [[ "$(cat "$REQ_STAMP" 2>/dev/null)" != "$wanted" ]]; then
    say "installing pinned requirements into $VENV (first time: a few minutes)"
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQUIREMENTS"
    echo "$wanted" > "$REQ_STAMP"
else
    say "requirements already installed"
fi

# Rebuild only when the package structure changed: with --symlink-install, edits to
# existing Python modules and config files need no rebuild.
cd "$ROOT/ros_ws"
inputs="$( (find src -type f \( -name '*.py' -o -name '*.yaml' -o -name '*.cfg' -o -name '*.xml' \
              -o -path '*/resource/*' \) -print | LC_ALL=C sort; \
           cat src/*/setup.py src/*/setup.cfg src/*/package.xml) | sha256sum | cut -d' ' -f1)"
if [[ -f install/setup.bash && "$(cat "$BUILD_STAMP" 2>/dev/null)" == "$inputs" ]]; then
    say "workspace already built"
else
    say "building ros_ws with colcon (symlink install)"
    # shellcheck disable=SC1091
    source "$VENV/bin/activate"
    colcon --log-base log build --symlink-install --event-handlers console_cohesion- summary+ \
        || die "colcon build failed (see ros_ws/log/latest_build)"
    echo "$inputs" > "$BUILD_STAMP"
fi
say "done"
