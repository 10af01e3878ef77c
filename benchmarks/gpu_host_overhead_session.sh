#!/usr/bin/env bash
# One call on the GPU host (after Warp is set up) that times the session of 2026-12-21 evening's
# changes against the tree the H200 timed before them (b17c30d): the closed-form Adams-Bashforth
# weights (its step was host-bound), the sort's whole-record gathers, and Eq. 19's pass skipped for
# spheres. In it: the before/after of both schemes (gpu_before_after.sh, the channel's first rates
# compared to the bit), the GPU time of every kernel of the four-sphere campaign's batch (kernel_profile.py
# of throughput.py's campaign:... case: the campaign stepped at half the pipe's rate) beside the
# Segre-Silberberg channel's. It also stashes any carried store pieces (gpu_campaigns_session.sh 0).
# About 9 minutes. Everything under $OUT. The captured steps of both schemes and cells a third of the
# search radius wide are another call's (gpu_capture_check.sh).
#   t=$(mktemp -d); git archive b17c30d | tar -x -C "$t"; rm -rf "$t"/{reports,tests,docs}
#   tar -cf .devwarp/b17c30d.tar -C "$t" .      # here, once: the tree before (0.8 MB)
#   bash benchmarks/gpu_host_overhead_session.sh .devwarp/b17c30d.tar
set -o pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
base=$1
bash benchmarks/gpu_campaigns_session.sh 0 | tee "$out/store.txt"
THROUGHPUT_ARGS="--integrator midpoint,adams_bashforth3" OUT="$out" timeout 420 \
  bash benchmarks/gpu_before_after.sh pipe:3e4,pipe:1e6,segre_silberberg "$base" .
timeout 120 python benchmarks/kernel_profile.py --device cuda:0 \
  --cases campaign:campaigns/single_sphere.toml:gpu_settle_wendland,segre_silberberg --out "$out/profile.json" 2>&1 \
  | grep -v "CUDA warning" | tee "$out/profile.txt"
