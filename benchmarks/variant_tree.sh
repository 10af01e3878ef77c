#!/usr/bin/env bash
# A tree for gpu_before_after.sh: HEAD as `git archive` (no reports, tests or docs) with sed
# expressions applied to files of it, each given as FILE EXPRESSION; for trying a change on the
# GPU beside the tree it modifies, in one call, before committing it.
# The register caps of the README's throughput section (a decorator followed by its kernel's def,
# through sed's two-line window):
#   cap='$!N;s/^@wp.kernel\ndef \(xsph_correction\)/@wp.kernel(cuda_max_registers=48)\ndef \1/;P;D'
#   cap2='$!N;s/^@wp.kernel\ndef \(fluid_rates\)/@wp.kernel(cuda_max_registers=64)\ndef \1/;P;D'
#   bash benchmarks/variant_tree.sh .devwarp/caps.tar solver/kernels/sph.py "$cap" solver/kernels/sph.py "$cap2"
set -euo pipefail
out=$1; shift
tree=$(mktemp -d)
git archive HEAD | tar -x -C "$tree"
rm -rf "$tree/reports" "$tree/tests" "$tree/docs"
while [ $# -ge 2 ]; do
  before=$(md5sum "$tree/$1")
  sed -i "$2" "$tree/$1"
  [ "$(md5sum "$tree/$1")" != "$before" ] || { echo "variant_tree: '$2' changed nothing in $1" >&2; exit 1; }
  shift 2
done
tar -cf "$out" -C "$tree" .
rm -rf "$tree"
echo "$out: HEAD $(git rev-parse --short HEAD) with the changes above"
