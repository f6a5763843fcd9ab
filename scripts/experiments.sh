#!/usr/bin/env bash
# The offline studies: controller study, ablation of the robust adaptation law, optimiser study
# (the paper's GA, its variants, CMA-ES and DE; Lévy vs fixed probabilities), delay study
# (broadcast vs directed chain) and consensus study (broadcast vs first-order consensus).
#   scripts/experiments.sh [--quick] [--out DIR]
# Full mode writes to docs/results (the committed results) and took about 35 minutes on
# 2 cores with the studies one after the other; it is not part of CI. --quick (fewer
# replications/seeds, short runs) took 3.5 minutes on a slow 2-core machine (5.8 one after
# the other) and writes to a new scratch folder (printed) unless --out is given, so it never
# overwrites the committed results by accident.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
quick=(); out=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --quick) quick=(--quick); shift ;;
        --out) out="${2:?--out needs a folder}"; shift 2 ;;
        -h|--help) sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "experiments: unknown argument '$1'" >&2; exit 2 ;;
    esac
done
if [[ -z "$out" ]]; then
    if [[ ${#quick[@]} -gt 0 ]]; then out="$(mktemp -d "${TMPDIR:-/tmp}/experiments-quick.XXXXXX")"
    else out="$ROOT/docs/results"; fi
fi
echo "experiments: writing to $out"
if [[ ! -f "$ROOT/ros_ws/install/setup.bash" ]]; then "$ROOT/scripts/setup.sh"; fi
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
# The ablation (the longest, its cells on two processes) beside the other studies, one after
# the other: no result depends on it, each study seeds its own generators.
python -m gakf_tuner.ablation --out "$out" --jobs 2 "${quick[@]}" &
ablation=$!
trap 'kill "$ablation" 2>/dev/null || true' EXIT
python -m gakf_tuner.controller_study --out "$out" "${quick[@]}"
python -m gakf_tuner.optimizer_study --out "$out" "${quick[@]}"
python -m gakf_tuner.delay_study --out "$out" "${quick[@]}"
python -m gakf_tuner.consensus_study --out "$out" "${quick[@]}"
wait "$ablation"
trap - EXIT
echo "experiments: results in $out"
