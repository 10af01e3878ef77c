#!/usr/bin/env bash
# The two forms of the pair loops (solver/kernels/sph.py: direct, and neighbours gathered first)
# on the GPU in one call, one tree: throughput of one large run, a batch of 64 small ones and the
# Segre-Silberberg channel in each form; the gathered form at neighbour reach 1 and 3 besides the
# default 2; and the first rate evaluation of the channel compared between the forms. Results
# (JSON per form, table.txt, rates.txt) under $OUT.
#   bash benchmarks/gpu_pair_loops.sh
set -o pipefail
export PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
cases=${1:-pipe:1e6,batch:64x3e4,segre_silberberg}
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$out/gpu.txt"
for loops in direct gathered; do
  python benchmarks/throughput.py --device cuda:0 --cases "$cases" --pair-loops $loops \
    --out "$out/throughput_$loops.json" 2>&1 | grep -v "CUDA warning" | tee -a "$out/table.txt"
  python benchmarks/first_rates.py --device cuda:0 --pair-loops $loops --out "$out/rates_$loops.npz"
done
python benchmarks/first_rates.py --compare "$out/rates_direct.npz" "$out/rates_gathered.npz" | tee "$out/rates.txt"
for reach in 1 3; do
  python benchmarks/throughput.py --device cuda:0 --cases pipe:1e6 --pair-loops gathered --reach $reach \
    --out "$out/throughput_gathered_reach$reach.json" 2>&1 | grep -v "CUDA warning" | tee -a "$out/table.txt"
done
