#!/usr/bin/env bash
# Several scales of one campaign on the GPU host in one call, each in a store of its own: a store holds one
# campaign name at one scale, so gpu_campaigns_session.sh would mix them. Each NAME:SCALE runs through
# gpu_campaigns_session.sh with PINCH_RUNS=/tmp/pinch-runs-SCALE and OUT=$OUT/SCALE, one after another, until
# the time budget (first argument, seconds) is spent; a scale cut short resumes from its checkpoint on the next
# call on a warm machine. For example, single_sphere's four 3 dx systematics (about 7 minutes of an H100):
#   OUT=$OUT bash benchmarks/gpu_scales_session.sh 540 single_sphere:gpu_systematics_period_40a \
#     single_sphere:gpu_systematics_no_xsph single_sphere:gpu_systematics_sound_speed_20 single_sphere:gpu_systematics_reynolds_30
set -o pipefail
out=${OUT:-out}
budget=$1; shift
deadline=$((SECONDS + budget))
for campaign in "$@"; do
  scale=${campaign#*:}
  [ "$scale" != "$campaign" ] || { echo "$campaign: name it as NAME:SCALE"; exit 2; }
  left=$((deadline - SECONDS))
  [ "$left" -gt 90 ] || { echo "$campaign: no time left" | tee -a "$out/scales.txt"; continue; }
  mkdir -p "$out/$scale"
  PINCH_RUNS=/tmp/pinch-runs-$scale OUT=$out/$scale bash "$(dirname "$0")/gpu_campaigns_session.sh" "$left" "$campaign"
done
