#!/usr/bin/env bash
# About 3 minutes on the GPU host (after Warp is set up): captured steps against launched ones to the
# bit under both schemes (tests/solver/test_integrator.py on cuda:0), both schemes at 3e4 markers with
# and without captured steps, where a step is launch-bound, and cells a third of the search radius
# wide (--reach 3: more, smaller cells, fewer candidates per neighbour; 2 is the default) under the
# one-evaluation scheme. Under $OUT.
set -o pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
PINCH_TEST_DEVICE=cuda:0 timeout 100 python -m pytest -q -p no:cacheprovider tests/solver/test_integrator.py -k captured \
  2>&1 | tail -3 | tee "$out/pytest_capture.txt"
for flag in "" --capture; do
  timeout 60 python benchmarks/throughput.py --device cuda:0 --cases pipe:3e4 --integrator midpoint,adams_bashforth3 $flag \
    --out "$out/pipe3e4${flag:+_captured}.json" 2>&1 | grep -v "CUDA warning" | tee -a "$out/capture.txt"
done
timeout 90 python benchmarks/throughput.py --device cuda:0 --cases pipe:1e6,segre_silberberg --reach 3 \
  --integrator adams_bashforth3 --out "$out/reach3.json" 2>&1 | grep -v "CUDA warning" | tee "$out/reach3.txt"
