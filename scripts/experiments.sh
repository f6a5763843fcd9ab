#!/usr/bin/env bash
# The offline studies: controller study, ablation of the robust adaptation law, GA study (Lévy
# vs fixed probabilities) and delay study (broadcast vs directed chain).
#   scripts/experiments.sh [--quick] [--out DIR]      (default DIR: docs/results)
# --quick takes well under a minute (3 replications/seeds, short runs); the full mode takes
# about 15 minutes on 2 cores and is not part of CI.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
quick=(); out="$ROOT/docs/results"
while [[ $# -gt 0 ]]; do
    case "$1" in
        --quick) quick=(--quick); shift ;;
        --out) out="${2:?--out needs a folder}"; shift 2 ;;
        -h|--help) sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "experiments: unknown argument '$1'" >&2; exit 2 ;;
    esac
done
if [[ ! -f "$ROOT/ros_ws/install/setup.bash" ]]; then "$ROOT/scripts/setup.sh"; fi
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
python -m gakf_tuner.controller_study --out "$out" "${quick[@]}"
python -m gakf_tuner.ablation --out "$out" "${quick[@]}"
python -m gakf_tuner.ga_study --out "$out" "${quick[@]}"
python -m gakf_tuner.delay_study --out "$out" "${quick[@]}"
