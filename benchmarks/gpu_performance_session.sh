#!/usr/bin/env bash
# The performance issue's GPU runs in one call: the throughput table of this tree (large runs,
# 64 batched replicas, the Segre-Silberberg channel, the step's phases), the same table for a
# baseline tree given as a tar (before/after in one call, same card), and the batch, kernel and
# neighbour tests on CUDA. Results under $OUT. Run from the repository root on the GPU host after
# Warp is set up (see ../shared/device):
#   bash benchmarks/gpu_performance_session.sh [baseline.tar]
set -o pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$out/gpu.txt"
python benchmarks/throughput.py --device cuda:0 --out "$out/throughput.json" 2>&1 | tee "$out/throughput.txt"
if [ -n "$1" ]; then
  base=$(mktemp -d); tar -xf "$1" -C "$base"
  (cd "$base" && PYTHONPATH=/tmp/site:$base python benchmarks/throughput.py --device cuda:0 --sizes 3e4,1e6,4e6 \
     --reach 2 --out "$out/baseline.json") 2>&1 | tee "$out/baseline.txt"
fi
PINCH_TEST_DEVICE=cuda:0 python -m pytest -q tests/solver/test_batch.py tests/solver/test_kernels.py \
  tests/solver/test_neighbours.py 2>&1 | tail -4 | tee "$out/pytest_cuda.txt"
