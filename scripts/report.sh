#!/usr/bin/env bash
# Figures (paper Fig. 9-16 style), metrics.json and summary.md from a bag alone.
#   scripts/report.sh BAG OUTDIR
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ $# -ne 2 ]]; then echo "usage: scripts/report.sh BAG OUTDIR" >&2; exit 2; fi
if [[ ! -f "$ROOT/ros_ws/install/setup.bash" ]]; then "$ROOT/scripts/setup.sh"; fi
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
exec python -m formation_broadcast.report "$1" "$2"
