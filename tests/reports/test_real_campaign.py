"""A report built from a tiny real campaign: the solver runs it through the ensemble, the report reads the store."""

import json
import shutil

from ensemble.cli import main
from reports import build_report

from .test_report import check_agreement

CAMPAIGN = """
[campaign]
name = "tiny_spheres"
description = "three replicas of one sphere at a random position in a short pipe"
replicas = 3
seed = 7

[base]
domain = "pipe"
radius = 1.0e-3
reynolds = 5.0
markers_per_body_radius = 2
length_in_body_radii = 8

[base.fluid]
density = 1000.0
viscosity = 1.0e-3

[base.body]
shape = "sphere"
radius_ratio = 0.25

[base.time]
end_time = 0.01
sample_interval = 0.005

[placement]
bodies = 1

[analysis]
figures = ["trajectories", "velocity_profile"]
resamples = 200
"""


def test_report_of_a_real_campaign(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(CAMPAIGN)
    root = tmp_path / "runs"
    assert main(["run", str(path), "--root", str(root), "--device", "cpu"]) == 0
    assert main(["collect", str(path), "--root", str(root)]) == 0
    out = tmp_path / "report"
    report = build_report(root / "tiny_spheres", out)
    page, metrics = check_agreement(out, report, ["trajectories", "velocity_profile"])
    p = metrics["provenance"]
    assert (p["runs_expected"], p["runs_collected"], p["runs_failed"]) == (3, 3, 0)
    assert metrics["domain"]["bodies"] == 3
    manifest = json.loads((root / "tiny_spheres" / "manifest.json").read_text())
    assert len({run["id"] for run in manifest["runs"]}) == 3
    assert "tiny_spheres" in page and (root / "tiny_spheres" / "collection.nc").exists()
    # 10 ms into the start-up from rest (R^2/nu = 1 s) the fluid off the wall moves as a plug that the body force
    # accelerates; a neutrally buoyant sphere there moves with it (within 5%, at 2 markers a radius), and the plug
    # does not turn, so the spin has no yardstick (None)
    bodies = metrics["motion"]["bodies"]
    assert len(bodies) == 3 and all(abs(b["slip_ratio"] - 1) < 0.05 for b in bodies), bodies
    assert all(b["spin_ratio"] is None and b["shear_reynolds_number"] < 1e-3 for b in bodies), bodies


def test_a_report_is_rebuilt_from_the_data_it_keeps_once_its_store_is_gone(tmp_path):
    """A report keeps its runs' data (no checkpoints) beside it; `pinch report DATA` rebuilds the
    same numbers from it after the store is deleted, also in place (-o the report's own directory)."""
    path = tmp_path / "tiny.toml"
    path.write_text(CAMPAIGN.replace("replicas = 3", "replicas = 2"))
    root = tmp_path / "runs"
    assert main(["run", str(path), "--root", str(root), "--device", "cpu"]) == 0
    out = tmp_path / "report"
    assert main(["report", str(path), "--root", str(root), "-o", str(out)]) == 0
    first = json.loads((out / "metrics.json").read_text())
    assert sorted(p.name for p in (out / "data").iterdir()) == ["campaign.toml", "manifest.json", "runs"]
    shutil.rmtree(root)
    for rebuilt_in in (tmp_path / "elsewhere", out):
        assert main(["report", str(out / "data"), "-o", str(rebuilt_in)]) == 0
        rebuilt = json.loads((rebuilt_in / "metrics.json").read_text())
        assert {k: v for k, v in rebuilt.items() if k != "provenance"} == {k: v for k, v in first.items() if k != "provenance"}
        p, q = rebuilt["provenance"], first["provenance"]
        assert (p["runs_collected"], p["cpu_hours"], p["campaign_file_sha256"]) == \
               (q["runs_collected"], q["cpu_hours"], q["campaign_file_sha256"])
    assert len(list((out / "data" / "runs").glob("*/result.nc"))) == 2
