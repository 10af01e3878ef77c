"""Every campaign file of the paper's studies: it loads and expands at each scale, estimates at ci
and gpu scale, and its ci scale runs to the end with the real solver."""

import json
from pathlib import Path

import pytest

from ensemble.cli import main
from ensemble.estimate import estimate, find_rate
from ensemble.expand import expand
from ensemble.schema import load_campaign

CAMPAIGNS_DIR = Path(__file__).parents[2] / "campaigns"
CAMPAIGNS = sorted(CAMPAIGNS_DIR.glob("*.toml"))
STUDIES = ["poiseuille_transient", "cylinder_2d", "single_sphere", "segre_silberberg", "reynolds_sweep",
           "concentration", "interparticle_distance", "spheroid_skewness", "sphere_size", "dense_ellipsoids"]


def scales(path: Path) -> list[str]:
    import tomllib

    return sorted(tomllib.loads(path.read_text()).get("scale", {}))


def test_every_study_of_the_paper_has_a_campaign_with_the_three_scales():
    """ci, gpu and paper at least (a study may add its own, e.g. cylinder_2d's gpu_fine)."""
    names = {p.stem for p in CAMPAIGNS}
    assert set(STUDIES) <= names
    for name in STUDIES:
        assert {"ci", "gpu", "paper"} <= set(scales(CAMPAIGNS_DIR / f"{name}.toml")), name


@pytest.mark.parametrize("path", CAMPAIGNS, ids=lambda p: p.stem)
def test_campaign_expands_at_every_scale_and_estimates(path):
    for scale in [None, *scales(path)]:
        runs = expand(load_campaign(path, scale))
        assert runs and len({r.id for r in runs}) == len(runs)
        if scale != "paper":
            costs = estimate(runs, find_rate(rate=2e8))
            assert all(c.markers > 0 and c.steps > 0 for c in costs)


@pytest.mark.parametrize("path", [p for p in CAMPAIGNS if "ci" in scales(p)], ids=lambda p: p.stem)
def test_ci_scale_runs_to_the_end(path, tmp_path):
    root = tmp_path / "runs"
    assert main(["run", str(path), "--scale", "ci", "--root", str(root), "--device", "cpu"]) == 0
    store = next(root.iterdir())
    manifest = json.loads((store / "manifest.json").read_text())
    for run in manifest["runs"]:
        status = json.loads((store / "runs" / run["id"] / "status.json").read_text())
        assert status["state"] == "done" and (store / "runs" / run["id"] / "result.nc").exists()


@pytest.mark.parametrize("path", CAMPAIGNS, ids=lambda p: p.stem)
def test_references_named_by_a_campaign_exist(path):
    from analysis import load_reference

    for name in load_campaign(path).analysis.get("reference", []):
        assert len(load_reference(name).table) > 0, name


REPORT_MANIFESTS = sorted((CAMPAIGNS_DIR.parent / "reports").glob("*/data/manifest.json"))


@pytest.mark.parametrize("manifest_path", REPORT_MANIFESTS, ids=lambda p: p.parents[1].name)
def test_a_committed_report_s_scale_still_expands_to_its_runs(manifest_path):
    """A report that carries its runs (data/) names the campaign and scale that made them: that scale,
    as the campaign file now reads (through any ``extends``), expands to the same run ids, so that a
    ``pinch run`` of it on the report's store finds them done and a new store reruns the same runs."""
    manifest = json.loads(manifest_path.read_text())
    campaign = CAMPAIGNS_DIR / f"{manifest['campaign']}.toml"
    expanded = expand(load_campaign(campaign, manifest["scale"]))
    assert sorted(r.id for r in expanded) == sorted(r["id"] for r in manifest["runs"])


def test_the_estimate_names_the_limit_that_sets_each_runs_step():
    """single_sphere's resolution study under the Adams-Bashforth scheme at C = 0.6: at a = 3 dx the
    acoustic limit sets the step, from 4 dx on the scheme's viscous limit (which shrinks as dx^2, the
    acoustic one as dx); under the midpoint rule, whose viscous limit is 1 / (0.7 * 3/11) times as long,
    the acoustic one at 6 dx too. A fixed step is named as such."""
    import dataclasses

    from ensemble.estimate import step_limit

    runs = expand(load_campaign(CAMPAIGNS_DIR / "single_sphere.toml", "gpu_resolution_from_above"))
    by_resolution = {run.parameters["base.markers_per_body_radius"]: run.config for run in runs}
    assert [step_limit(by_resolution[n]) for n in (3, 4, 5, 6)] == ["acoustic", "viscous", "viscous", "viscous"]
    finest = by_resolution[6]
    midpoint = finest.replace(time=dataclasses.replace(finest.time, integrator="midpoint"))
    assert step_limit(midpoint) == "acoustic"
    fixed = finest.replace(time=dataclasses.replace(finest.time, fixed_time_step=1e-6))
    assert step_limit(fixed) == "fixed"
    (cost,) = estimate([runs[0]], find_rate(rate=2e8))
    assert cost.limit == "acoustic"
