#!/usr/bin/env bash
# The paper's campaigns at their gpu scale on the GPU host, through the dask executor (one GPU
# worker, runs packed into batches), then the run stores (results and statuses; no checkpoints
# or kept final states, the 5 dx sphere pair's being 170 MB) as runs.tgz under $OUT for
# `pinch collect` and `pinch report` elsewhere. The campaigns run one after another until the
# time budget (first argument, seconds) is spent; the store lives in
# $PINCH_RUNS (default /tmp/pinch-runs, which a warm machine keeps between calls) and batches
# checkpoint every 30 s (about 1 s to write the four spheres' 76 MB), so a campaign cut short resumes on the next
# call where it stopped, having lost 15 s on average.
# A campaign is named alone (its gpu scale) or as NAME:SCALE.
#   bash benchmarks/gpu_campaigns_session.sh 500 poiseuille_transient cylinder_2d cylinder_2d:gpu_fine ...
# Across sessions (a machine is held 30 minutes at most): with PINCH_STORE_OUT=1 the whole store,
# checkpoints included, also comes back as store.tgz.partNN (15 MiB pieces, at most 4); put them in
# .devwarp/store/ here and carry them in the next session's calls (after Warp is set up): a machine
# without a store starts from it, and the batches resume from their checkpoints. A call's 64 MiB may
# not hold the working tree and every piece, so each call stashes the pieces it carries in
# /tmp/pinch-store-parts (kept while the machine is warm) and the store is unpacked once the
# stash is a whole archive; until then the call stops before any campaign, which would otherwise
# start afresh. For example (4 sphere runs, 3 pieces): call C carries part00 with the pip wheels,
# `bash benchmarks/gpu_campaigns_session.sh 0`; call D carries part01 and part02 and names the campaigns.
set -o pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
out=${OUT:-out}; mkdir -p "$out"
root=${PINCH_RUNS:-/tmp/pinch-runs}
budget=$1; shift
carried=.devwarp/store stash=/tmp/pinch-store-parts
if ls "$carried"/store.tgz.part* >/dev/null 2>&1; then
  mkdir -p "$stash" && cp "$carried"/store.tgz.part* "$stash"/
fi
if [ ! -d "$root" ] && ls "$stash"/store.tgz.part* >/dev/null 2>&1; then
  if cat "$stash"/store.tgz.part* | gzip -t 2>/dev/null; then
    mkdir -p "$(dirname "$root")"
    cat "$stash"/store.tgz.part* | tar -xzf - -C "$(dirname "$root")" && echo "store: resumed from $stash" | tee "$out/store.txt"
  else
    echo "store: $(ls "$stash"/store.tgz.part* | wc -l) pieces stashed in $stash, not yet a whole archive:" \
      "carry the rest in the next call (no campaign runs until then)" | tee "$out/store.txt"
    exit 0
  fi
fi
[ "$#" -gt 0 ] || { echo "no campaigns named"; exit 0; }
deadline=$((SECONDS + budget))
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader | tee "$out/gpu.txt"
for campaign in "$@"; do
  name=${campaign%%:*}; scale=gpu
  [ "$name" = "$campaign" ] || scale=${campaign#*:}
  left=$((deadline - SECONDS))
  [ "$left" -gt 90 ] || { echo "$campaign: no time left" | tee -a "$out/campaigns.txt"; continue; }
  start=$SECONDS
  # --stop-after: the batches checkpoint and stop 45 s before the budget ends (exit 75, runs pending), the
  # rest being for the dask cluster to close and the store to be packed; the SIGINT of timeout is the net
  # behind it (the manager then closes its cluster and keeps the checkpoints, losing the work since the last).
  # --keep-final-state: a finished batch keeps its state, so the same runs given a later end time go on from it
  timeout -s INT -k 30 "$left" python -m ensemble.cli run "campaigns/$name.toml" --scale "$scale" --executor dask \
    --gpus 0 --root "$root" --checkpoint-every 30 --stop-after $((left - 45)) --keep-final-state 2>&1 | grep -v "CUDA warning" | tail -6 \
    | tee -a "$out/campaigns.txt"
  echo "$campaign: exit ${PIPESTATUS[0]} after $((SECONDS - start)) s" | tee -a "$out/campaigns.txt"
done
for d in "$root"/*/; do python -m ensemble.cli status "$d" 2>&1 | tail -12; done > "$out/status.txt"
# the runs in progress as of their last checkpoint (interim.nc, which runs.tgz leaves checkpoints out for); without
# this, runs.tgz carries the interim.nc of whichever collect ran last, a call or more behind
for d in "$root"/*/; do python -m ensemble.cli collect "$d" --in-progress -o "$out/$(basename "$d")_in_progress.nc" 2>&1 | tail -1; done
tar -czf "$out/runs.tgz" --exclude=checkpoints --exclude=final -C "$(dirname "$root")" "$(basename "$root")"
if [ "${PINCH_STORE_OUT:-0}" = 1 ]; then
  tar -czf - --exclude=collection.nc -C "$(dirname "$root")" "$(basename "$root")" | split -b 15M -d -a 2 - "$out/store.tgz.part"
  parts=$(ls "$out"/store.tgz.part* | wc -l)
  [ "$parts" -le 4 ] || echo "store: $parts pieces, more than the 4 that come back; carry fewer runs" | tee -a "$out/store.txt"
fi
