#!/usr/bin/env bash
# The main job: set up if needed, then the paper's circle experiment — three omni robots,
# the leader on the circle, two followers in a triangle, every node its own process —
# with the gain tuner and the recorder, for 40 s (or the seconds given as the first argument).
# Results (metrics, bag, report with figures, logs) go to runs/<timestamp>-demo/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
duration="${1:-40}"
"$ROOT/scripts/setup.sh"
out="$ROOT/runs/$(date +%Y%m%d-%H%M%S)-demo"
"$ROOT/scripts/run_formation.sh" --scenario circle --duration "$duration" --noise off --out "$out"
echo "[demo] done: $out holds metrics.json, the bag (bag/), the report (report/summary.md) and logs/"
