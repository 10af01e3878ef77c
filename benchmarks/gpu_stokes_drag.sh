#!/usr/bin/env bash
# The held sphere's drag and hydrodynamic radius (pinch validate stokes-drag) at 3 to 6 markers a
# radius on the GPU host (after Warp is set up); 5 markers took 6.4 minutes of one CPU core, 6 would take about 15.
# About a minute in all; the tables in $OUT/stokes_drag.txt.
set -o pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
for n in 3 4 5 6; do
  timeout 120 python -m ensemble.cli validate stokes-drag --markers-per-radius "$n" --device cuda:0 2>&1 \
    | grep -v "CUDA warning" | tee -a "$out/stokes_drag.txt"
done
