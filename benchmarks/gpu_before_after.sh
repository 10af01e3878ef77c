#!/usr/bin/env bash
# Optimisations' before/after on the GPU in one call: the throughput cases (first argument, default
# pipe:1e6,segre_silberberg) of each tree named after it, in order (a tar of the tree, or . for this
# one; default: .devwarp/baseline.tar then .), on the same card, and the first rate evaluation of
# the Segre-Silberberg channel (benchmarks/first_rates.py) of every tree compared with the first
# tree's, and with the first tree's rates after a one-ulp move of the fluid (the round-off scale).
# Results under $OUT: table.txt, rates.txt and throughput_K.json for tree K (0 = the first).
#   git archive HEAD -o .devwarp/baseline.tar   # before the change, here
# THROUGHPUT_ARGS passes further options to every tree's throughput.py (each tree must know them):
#   THROUGHPUT_ARGS="--integrator midpoint,adams_bashforth3" bash benchmarks/gpu_before_after.sh ...
#   bash benchmarks/gpu_before_after.sh pipe:1e6,segre_silberberg .devwarp/baseline.tar .
#   bash benchmarks/gpu_before_after.sh pipe:1e6 .devwarp/a.tar .devwarp/b.tar .   # two steps of a change
set -o pipefail
export PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
cases=${1:-pipe:1e6,segre_silberberg}; shift
[ $# -gt 0 ] || set -- .devwarp/baseline.tar .
here=$PWD; rates=$(mktemp -d)
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$out/gpu.txt"
k=0
for source in "$@"; do
  tree=$here
  if [ "$source" != . ]; then tree=$(mktemp -d); tar -xf "$source" -C "$tree"; fi
  echo "tree $k: $source" | tee -a "$out/table.txt"
  (cd "$tree" && PYTHONPATH=/tmp/site:$tree python benchmarks/throughput.py --device cuda:0 --cases "$cases" ${THROUGHPUT_ARGS:-} \
     --out "$out/throughput_$k.json") 2>&1 | grep -v "CUDA warning" | sed "s/^/$k: /" | tee -a "$out/table.txt"
  PYTHONPATH=/tmp/site:$tree python "$here/benchmarks/first_rates.py" --device cuda:0 --out "$rates/$k.npz"
  if [ "$k" -eq 0 ]; then
    PYTHONPATH=/tmp/site:$tree python "$here/benchmarks/first_rates.py" --device cuda:0 --perturb-ulp --out "$rates/ulp.npz"
    echo "rates of tree 0 with its fluid positions moved by one ulp (the round-off scale):" | tee -a "$out/rates.txt"
    python "$here/benchmarks/first_rates.py" --compare "$rates/0.npz" "$rates/ulp.npz" | tee -a "$out/rates.txt"
  else
    echo "rates of tree $k against tree 0:" | tee -a "$out/rates.txt"
    python "$here/benchmarks/first_rates.py" --compare "$rates/0.npz" "$rates/$k.npz" | tee -a "$out/rates.txt"
  fi
  k=$((k + 1))
done
