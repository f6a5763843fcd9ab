#!/usr/bin/env bash
# Every result the pages quote, written by one command, and the pages rendered from them.
#   scripts/results.sh [--list] [--only NAME...] [--quick] [--out DIR] [--render [--check]]
# Full mode writes docs/results/ (the committed results); --quick writes a scratch folder.
# --help says more.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh" >&2   # its progress on stderr: stdout is the results tool's
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
cd "$ROOT"
PYTHONPATH="$ROOT/scripts${PYTHONPATH:+:$PYTHONPATH}" exec python -m results_tool "$@"
