#!/usr/bin/env bash
# The offline studies: controller study, ablation of the robust adaptation law, optimiser study
# (the paper's GA, its variants, CMA-ES and DE; Lévy vs fixed probabilities), delay study
# (broadcast vs directed chain) and consensus study (broadcast vs first-order consensus).
#   scripts/experiments.sh [--quick] [--out DIR]
# Full mode writes to docs/results (the committed results) and takes about 35 minutes on
# 2 cores; it is not part of CI. --quick takes about two minutes (fewer replications/seeds,
# short runs) and writes to a new scratch folder (printed) unless --out is given, so it
# never overwrites the committed results by accident.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
quick=(); out=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --quick) quick=(--quick); shift ;;
        --out) out="${2:?--out needs a folder}"; shift 2 ;;
        -h|--help) sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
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
python -m gakf_tuner.controller_study --out "$out" "${quick[@]}"
python -m gakf_tuner.ablation --out "$out" "${quick[@]}"
python -m gakf_tuner.optimizer_study --out "$out" "${quick[@]}"
python -m gakf_tuner.delay_study --out "$out" "${quick[@]}"
python -m gakf_tuner.consensus_study --out "$out" "${quick[@]}"
echo "experiments: results in $out"
