#!/usr/bin/env bash
# Body and ensemble GPU runs in one call: cylinder migration (40 markers across, a = 5 dx) from
# three release positions and sphere migration (3 markers per radius; free from r/R = 0.3 and 0.8,
# rotation-suppressed from 0.3) running concurrently and stopping at a deadline; meanwhile the
# solver tests on CUDA and the quickstart campaign through the dask executor with one GPU worker.
# Everything is bundled in $OUT/results.tgz.
set -o pipefail
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
out=${OUT:-out}; work=/tmp/results; mkdir -p "$out" "$work"
deadline=${DEADLINE:-400}
for y in 0.15 0.4 0.6; do
  python benchmarks/validate_migration.py cylinder --release $y --resolution 40 --device cuda:0 --deadline $deadline \
    --out $work/cylinder_$y.json > $work/cylinder_$y.log 2>&1 &
done
for run in 0.3:free 0.8:free 0.3:no_rotation; do
  r=${run%%:*}; m=${run##*:}
  python benchmarks/validate_migration.py sphere --release $r --motion $m --device cuda:0 --deadline $deadline \
    --out $work/sphere_${r}_$m.json > $work/sphere_${r}_$m.log 2>&1 &
done
PINCH_TEST_DEVICE=cuda:0 python -m pytest -q tests/solver > $work/pytest_cuda.txt 2>&1
python -m ensemble.cli run campaigns/quickstart.toml --root /tmp/runs --executor dask --gpus 0 > $work/dask_run.txt 2>&1
python -m ensemble.cli status /tmp/runs/quickstart >> $work/dask_run.txt 2>&1
nvidia-smi --query-gpu=name,memory.used,utilization.gpu --format=csv >> $work/dask_run.txt
wait
tar czf "$out/results.tgz" -C "$work" .
tail -3 $work/pytest_cuda.txt; cat $work/dask_run.txt; cat $work/*.log
