#!/usr/bin/env bash
# Fuzz run: a formation under a stream of bad and forged messages (NaN, impossible poses,
# future stamps, broken gains) on every input topic, judged from its bag. Exit code 0 = every
# check held. All options go to the fuzz command:
#
#   scripts/fuzz.sh [--scenario circle] [--duration 40] [--warmup 15] [--fuzz-seconds 8]
#                   [--rate 180] [--seed 1] [--kill-leader off|on] [--bound 0.05] [--out DIR]
#                   (--help for all)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ ! -f "$ROOT/ros_ws/install/setup.bash" ]]; then "$ROOT/scripts/setup.sh"; fi
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
args=("$@")
if [[ " $* " != *" --out "* && " $* " != *" -h "* && " $* " != *" --help "* ]]; then
    args+=(--out "$ROOT/runs/$(date +%Y%m%d-%H%M%S)-fuzz")
fi
OMNI_FORMATION_ROOT="$ROOT" exec python -m formation_broadcast.fuzz "${args[@]}"
