#!/usr/bin/env bash
# The main job: on a fresh clone, set up, train the paper's networks on the built-in
# synthetic street scenes (two-stage schedule, at most ~15 minutes on a 2-core CPU),
# evaluate on held-out scenes against a constant-depth baseline, print the metrics
# table and leave preview PNGs in runs/main/.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
# shellcheck disable=SC1091
. .venv/bin/activate
python -m pip install --quiet --upgrade pip
# Reuse an installed torch; otherwise the CPU build on this machine's disk. --no-compile:
# byte-compiling all of torch's modules at install time costs more than compiling the few
# that the two commands below import.
python -c "import torch" 2>/dev/null || python -m pip install --quiet --no-compile "torch==2.13.0"
python -m pip install --quiet -e ".[sfm]"

out="${1:-runs/main}"
# --overwrite: a rerun replaces the previous main run in "$out" (a train into a used folder is refused).
depthnormal train --recipe quick --out-dir "$out" --overwrite
depthnormal evaluate "$out/checkpoint.pt" --scenes 16
echo "previews: $(ls "$out"/preview_*.png | tr '\n' ' ')"
