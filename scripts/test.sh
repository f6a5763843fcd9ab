#!/usr/bin/env bash
# Set up if needed, then run every test: package tests (ros_ws/src/*/test) and tests/.
# Exits non-zero on any failure and when no test ran. Extra arguments go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
cd "$ROOT"
status=0
python -m pytest ros_ws/src/*/test tests "$@" || status=$?
if [[ $status -eq 5 ]]; then
    echo "[test] ERROR: no test ran" >&2
fi
exit $status
