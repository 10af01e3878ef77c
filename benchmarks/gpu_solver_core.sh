#!/usr/bin/env bash
# The solver-core GPU runs in one call: the test suite on CUDA, transient Poiseuille at 20, 40 and
# 80 markers across, pipe flow at 40, and the throughput table. Results under $OUT.
# Run from the repository root on the GPU host after Warp is set up (see ../shared/device).
set -o pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$out/gpu.txt"
PINCH_TEST_DEVICE=cuda:0 python -m pytest -q -x tests/solver 2>&1 | tail -5 | tee "$out/pytest_cuda.txt"
for n in 20 40 80; do
  python -m ensemble.cli validate poiseuille --markers-across $n --device cuda:0 2>&1 | grep -v "CUDA warning" | tee -a "$out/poiseuille.txt"
done
python -m ensemble.cli validate pipe --markers-across 40 --device cuda:0 2>&1 | tee "$out/pipe.txt"
python benchmarks/throughput.py --device cuda:0 --out "$out/throughput.json" 2>&1 | tee "$out/throughput.txt"
