#!/usr/bin/env bash
# The paper's campaigns at their gpu scale on the GPU host, through the dask executor (one GPU
# worker, runs packed into batches), then the run stores (results and statuses, no checkpoints)
# as runs.tgz under $OUT for `pinch collect` and `pinch report` elsewhere. The campaigns run one
# after another until the time budget (first argument, seconds) is spent; the store lives in
# $PINCH_RUNS (default /tmp/pinch-runs, which a warm machine keeps between calls) and batches
# checkpoint every minute, so a campaign cut short resumes on the next call where it stopped.
# A campaign is named alone (its gpu scale) or as NAME:SCALE.
#   bash benchmarks/gpu_campaigns_session.sh 500 poiseuille_transient cylinder_2d cylinder_2d:gpu_fine ...
# Across sessions (a machine is held 30 minutes at most): with PINCH_STORE_OUT=1 the whole store,
# checkpoints included, also comes back as store.tgz.partNN (15 MiB pieces, at most 4); put them in
# .devwarp/store/ here and carry that folder in a call of the next session (after Warp is set up):
# a machine without a store starts from it, and the batches resume from their checkpoints.
set -o pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
root=${PINCH_RUNS:-/tmp/pinch-runs}
budget=$1; shift
carried=.devwarp/store
if [ ! -d "$root" ] && ls "$carried"/store.tgz.part* >/dev/null 2>&1; then
  mkdir -p "$(dirname "$root")"
  cat "$carried"/store.tgz.part* | tar -xzf - -C "$(dirname "$root")" && echo "store: resumed from $carried" | tee "$out/store.txt"
fi
deadline=$((SECONDS + budget))
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee "$out/gpu.txt"
for campaign in "$@"; do
  name=${campaign%%:*}; scale=gpu
  [ "$name" = "$campaign" ] || scale=${campaign#*:}
  left=$((deadline - SECONDS))
  [ "$left" -gt 20 ] || { echo "$campaign: no time left" | tee -a "$out/campaigns.txt"; continue; }
  start=$SECONDS
  # SIGINT, so that the manager closes its dask cluster (no worker left on the GPU) and keeps the checkpoints
  timeout -s INT -k 30 "$left" python -m ensemble.cli run "campaigns/$name.toml" --scale "$scale" --executor dask \
    --gpus 0 --root "$root" --checkpoint-every 60 2>&1 | grep -v "CUDA warning" | tail -6 | tee -a "$out/campaigns.txt"
  echo "$campaign: exit ${PIPESTATUS[0]} after $((SECONDS - start)) s" | tee -a "$out/campaigns.txt"
done
for d in "$root"/*/; do python -m ensemble.cli status "$d" 2>&1 | tail -12; done > "$out/status.txt"
tar -czf "$out/runs.tgz" --exclude=checkpoints -C "$(dirname "$root")" "$(basename "$root")"
if [ "${PINCH_STORE_OUT:-0}" = 1 ]; then
  tar -czf - --exclude=collection.nc -C "$(dirname "$root")" "$(basename "$root")" | split -b 15M -d -a 2 - "$out/store.tgz.part"
  parts=$(ls "$out"/store.tgz.part* | wc -l)
  [ "$parts" -le 4 ] || echo "store: $parts pieces, more than the 4 that come back; carry fewer runs" | tee -a "$out/store.txt"
fi
