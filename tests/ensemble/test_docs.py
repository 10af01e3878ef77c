"""The examples in docs/campaigns.md and docs/cluster.md work as written."""

from __future__ import annotations

import re

import pytest
import yaml

from ensemble.expand import expand
from ensemble.schema import load_campaign

from .conftest import REPO


def blocks(doc: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", (REPO / "docs" / doc).read_text(encoding="utf-8"), flags=re.S)


def test_the_complete_campaign_example_expands(tmp_path):
    example, scales, _, analysis = blocks("campaigns.md", "toml")
    path = tmp_path / "example.toml"
    path.write_text(example, encoding="utf-8")
    runs = expand(load_campaign(path, "ci"))
    assert len(runs) == 2 * 2 and all(1 <= len(r.config.bodies) <= 16 for r in runs)
    assert load_campaign(path).replicas == 192
    # The [analysis] example is valid with the example's sweep.
    path.write_text(example.split("[analysis]")[0] + analysis, encoding="utf-8")
    assert load_campaign(path, "ci").analysis["parameter"] == "base.reynolds"


def test_the_extends_example_is_the_ci_scale_at_one_sweep_point(tmp_path):
    example, _, extended, _ = blocks("campaigns.md", "toml")
    path = tmp_path / "example.toml"
    path.write_text(example.replace("[analysis]", extended + "\n[analysis]"), encoding="utf-8")
    coarse = expand(load_campaign(path, "short_coarse"))
    ci_at_60 = [r for r in expand(load_campaign(path, "ci")) if r.parameters["base.reynolds"] == 60.0]
    assert len(coarse) == 2 and [r.id for r in coarse] == [r.id for r in ci_at_60]


def test_the_slurm_example_submits_one_single_threaded_gpu_worker_per_job():
    dask_jobqueue = pytest.importorskip("dask_jobqueue")
    import dask

    (block,) = blocks("cluster.md", "yaml")
    # Merged over dask-jobqueue's defaults, as dask merges ~/.config/dask/jobqueue.yaml.
    settings = {f"jobqueue.slurm.{key}": value for key, value in yaml.safe_load(block)["jobqueue"]["slurm"].items()}
    with dask.config.set(settings), dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = dask_jobqueue.SLURMCluster(scheduler_options={"dashboard_address": ":0"})
        try:
            script = cluster.job_script()
        finally:
            cluster.close()
    assert "#SBATCH --gres=gpu:1" in script
    assert "#SBATCH -p gpu" in script and "#SBATCH -t 12:00:00" in script
    worker = [line for line in script.splitlines() if "distributed.cli.dask_worker" in line]
    assert len(worker) == 1 and "--nthreads 1" in worker[0] and "--nworkers" not in worker[0]  # one worker, one thread
    assert "source $HOME/pinch/.venv/bin/activate" in script
    assert "export DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0" in script
