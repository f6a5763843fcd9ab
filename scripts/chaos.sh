#!/usr/bin/env bash
# Chaos run: a formation under seeded node kills (and optional broadcast loss/delay), checked
# from its bag. Exit code 0 = every invariant held. All options go to the chaos command:
#
#   scripts/chaos.sh [--scenario circle] [--duration 60] [--seed 1] [--kills 4]
#                    [--kill-leader on|off] [--loss P] [--delay S] [--jitter S]
#                    [--bound M] [--containers K] [--out DIR]        (--help for all)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ ! -f "$ROOT/ros_ws/install/setup.bash" ]]; then "$ROOT/scripts/setup.sh"; fi
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
args=("$@")
if [[ " $* " != *" --out "* && " $* " != *" -h "* && " $* " != *" --help "* ]]; then
    args+=(--out "$ROOT/runs/$(date +%Y%m%d-%H%M%S)-chaos")
fi
OMNI_FORMATION_ROOT="$ROOT" exec python -m formation_broadcast.chaos "${args[@]}"
