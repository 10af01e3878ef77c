#!/usr/bin/env bash
# One call on the GPU host (after Warp is set up) that times the session of 2026-12-21 evening's
# changes against the tree the H200 timed before them (b17c30d): the closed-form Adams-Bashforth
# weights (its step was host-bound), the sort's whole-record gathers, and Eq. 19's pass skipped for
# spheres. In it: the before/after of both schemes (gpu_before_after.sh, the channel's first rates
# compared to the bit), the four-sphere campaign's batch as the campaign steps it (throughput.py
# campaign:...), the one-evaluation scheme at 3e4 markers with captured steps, and the captured
# against launched tests on the GPU under both schemes. It also stashes any carried store pieces
# (gpu_campaigns_session.sh 0). Everything under $OUT.
#   git archive b17c30d | ... > .devwarp/b17c30d.tar (the closing note of that session says how)
#   bash benchmarks/gpu_host_overhead_session.sh .devwarp/b17c30d.tar
set -o pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
base=$1
bash benchmarks/gpu_campaigns_session.sh 0 | tee "$out/store.txt"
THROUGHPUT_ARGS="--integrator midpoint,adams_bashforth3" OUT="$out" timeout 330 \
  bash benchmarks/gpu_before_after.sh pipe:3e4,pipe:1e6,segre_silberberg "$base" .
timeout 90 python benchmarks/throughput.py --device cuda:0 --cases campaign:campaigns/single_sphere.toml:gpu_settle_wendland \
  --steps 300 --out "$out/campaign.json" 2>&1 | grep -v "CUDA warning" | tee "$out/campaign.txt"
timeout 60 python benchmarks/throughput.py --device cuda:0 --cases pipe:3e4 --integrator adams_bashforth3 --capture \
  --out "$out/captured_ab3.json" 2>&1 | grep -v "CUDA warning" | tee "$out/captured_ab3.txt"
PINCH_TEST_DEVICE=cuda:0 timeout 90 python -m pytest -q -p no:cacheprovider tests/solver/test_integrator.py -k captured \
  2>&1 | tail -3 | tee "$out/pytest.txt"
