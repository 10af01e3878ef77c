#!/usr/bin/env bash
# The integrators side by side on the GPU in one call (after Warp is set up): throughput of the
# large pipe and the Segre-Silberberg channel (benchmarks/throughput.py) with the midpoint rule
# and with the Adams-Bashforth scheme (solver.integrator), into one JSON: ms per step, and the
# channel's simulated seconds per GPU-hour (at the default safety factor 0.25; a step costs the
# same whatever its length, so at 0.4 it is 1.6 times that). Committed under reports/benchmarks/,
# that JSON gives pinch estimate a rate per scheme. Results under $OUT: integrators.txt and
# throughput_integrators.json.
#   bash benchmarks/gpu_integrator_session.sh [cases]
set -o pipefail
export PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
cases=${1:-pipe:1e6,segre_silberberg}
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$out/gpu.txt"
python benchmarks/throughput.py --device cuda:0 --cases "$cases" --integrator midpoint,adams_bashforth3 \
  --out "$out/throughput_integrators.json" 2>&1 | grep -v "CUDA warning" | tee "$out/integrators.txt"
