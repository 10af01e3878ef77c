#!/usr/bin/env bash
# Several scales of one campaign on the GPU host in one call, each in a store of its own: a store holds one
# campaign name at one scale, so gpu_campaigns_session.sh would mix them. Each NAME:SCALE runs through
# gpu_campaigns_session.sh with PINCH_RUNS=/tmp/pinch-runs-SCALE and OUT=$OUT/SCALE, one after another, until
# the time budget (first argument, seconds) is spent; a scale cut short resumes from its checkpoint on the next
# call on a warm machine. For example, single_sphere's volume-held 3 dx runs (about 9 minutes of an H100):
#   OUT=$OUT bash benchmarks/gpu_scales_session.sh 540 single_sphere:gpu_systematics_conserve_volume \
#     single_sphere:gpu_systematics_conserve_volume_sound_speed_20
set -o pipefail
out=${OUT:-out}
budget=$1; shift
deadline=$((SECONDS + budget))
scales=()
for campaign in "$@"; do
  scale=${campaign#*:}
  [ "$scale" != "$campaign" ] || { echo "$campaign: name it as NAME:SCALE"; exit 2; }
  left=$((deadline - SECONDS))
  [ "$left" -gt 90 ] || { echo "$campaign: no time left" | tee -a "$out/scales.txt"; continue; }
  mkdir -p "$out/$scale"
  PINCH_RUNS=/tmp/pinch-runs-$scale OUT=$out/$scale bash "$(dirname "$0")/gpu_campaigns_session.sh" "$left" "$campaign"
  scales+=("$scale")
done
# A call brings back at most 8 files from $OUT and each scale leaves five, so they come back as one archive
# (tar -xzf scales.tgz here: a folder per scale, each with its runs.tgz and interim .nc).
if [ "${#scales[@]}" -gt 0 ]; then
  tar -czf "$out/scales.tgz" -C "$out" "${scales[@]}" && (cd "$out" && rm -rf "${scales[@]}")
fi
