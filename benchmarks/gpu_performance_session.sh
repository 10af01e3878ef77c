#!/usr/bin/env bash
# The performance issue's latest numbers in one call: the throughput table of this tree (large runs,
# 64 batched replicas, the Segre-Silberberg channel, the step's phases) as JSON, and the solver's
# kernel, neighbour, batch and arithmetic tests on CUDA. Results under $OUT. Before/after tables
# of a change are gpu_before_after.sh's. Run from the repository root on the GPU host after Warp
# is set up (see ../shared/device):
#   bash benchmarks/gpu_performance_session.sh
set -o pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee "$out/gpu.txt"
python benchmarks/throughput.py --device cuda:0 --out "$out/throughput.json" 2>&1 | grep -v "CUDA warning" \
  | tee "$out/throughput.txt"
PINCH_TEST_DEVICE=cuda:0 python -m pytest -q tests/solver/test_batch.py tests/solver/test_kernels.py \
  tests/solver/test_neighbours.py tests/solver/test_arithmetic.py 2>&1 | tail -4 | tee "$out/pytest_cuda.txt"
