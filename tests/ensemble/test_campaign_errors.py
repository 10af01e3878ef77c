"""Bad campaign files: each error names the file, the key path and the rule, and nothing runs."""

from __future__ import annotations

import pytest

from ensemble.expand import expand
from ensemble.schema import load_campaign
from ensemble.tables import CampaignError

from .conftest import pinch

GOOD = """
[campaign]
name = "bad"
replicas = 2
seed = 1

[base]
domain = "pipe"
radius = 1.0e-3
markers_across = 16
reynolds = 1.0

[base.time]
end_time = 0.01
sample_interval = 0.005
"""

BODY = """
[base.body]
shape = "sphere"
radius_ratio = 0.25

[placement]
bodies = 2
"""


def edit(old: str, new: str, text: str = GOOD) -> str:
    assert old in text
    return text.replace(old, new, 1)


CASES = [
    # (id, file text, --scale, key in the message, rule fragment)
    ("toml-syntax", GOOD + "\n[base\n", None, "", "not valid TOML"),
    ("unknown-table", GOOD + "\n[sweeps]\nbase.reynolds = [1.0]\n", None, "sweeps", "unknown table"),
    ("unknown-key", edit("replicas = 2", "replicas = 2\nreplica = 3"), None, "campaign.replica", "unknown key"),
    ("wrong-type", edit("replicas = 2", 'replicas = "four"'), None, "campaign.replicas", "whole number >= 1"),
    ("impossible-value", edit("replicas = 2", "replicas = 0"), None, "campaign.replicas", "whole number >= 1"),
    ("missing-key", edit('domain = "pipe"\n', ""), None, "base.domain", "is required"),
    ("bad-choice", edit('"pipe"', '"tube"'), None, "base.domain", "must be one of 'pipe', 'channel', 'duct'"),
    ("two-alternatives", edit("markers_across = 16", "markers_across = 16\nspacing = 1e-4"), None, "base",
     "give only one of spacing, markers_across"),
    ("odd-across-pipe", edit("markers_across = 16", "markers_across = 15"), None, "base.markers_across", "must be even"),
    ("negative-radius", edit("radius = 1.0e-3", "radius = -1.0e-3"), None, "base.radius", "must be a number > 0"),
    ("typo-in-fluid", GOOD + "\n[base.fluid]\nviscocity = 1e-3\n", None, "base.fluid.viscocity",
     "unknown key; expected one of background_pressure, conserve_volume, density"),
    ("fluid-flag-not-boolean", GOOD + "\n[base.fluid]\nconserve_volume = 1\n", None, "base.fluid.conserve_volume",
     "must be true or false"),
    ("fluid-kernel-unknown", GOOD + '\n[base.fluid]\nkernel = "quintic"\n', None, "base.fluid.kernel",
     "must be one of 'cubic_spline', 'wendland_c2'"),
    ("missing-end-time", edit("end_time = 0.01\n", ""), None, "base.time", "one of end_time, end_time_star is required"),
    ("channel-key-on-pipe", edit("reynolds = 1.0", "reynolds = 1.0\ndepth = 1e-3"), None, "base.depth",
     "applies to a channel domain only"),
    ("solver-rule", edit("markers_across = 16", "markers_across = 4"), None, "base.markers_across",
     "the resolved solver config is invalid: domain.radius: spans 4 marker spacings, fewer than the minimum 8"),
    ("solver-range", edit("reynolds = 1.0", "reynolds = 1.0\njitter = 0.5"), None, "base.jitter",
     "the resolved solver config is invalid: jitter: must lie in [0.0, 0.25]"),
    ("hold-not-boolean", edit("reynolds = 1.0", 'reynolds = 1.0\nhold_flow_rate = "yes"'), None, "base.hold_flow_rate",
     "must be true or false"),
    ("hold-from-rest", edit("reynolds = 1.0", "reynolds = 1.0\nhold_flow_rate = true"), None, "base.hold_flow_rate",
     'the resolved solver config is invalid: hold_flow_rate: starts from the steady laminar profile'),
    ("integrator-unknown", edit("sample_interval = 0.005", 'sample_interval = 0.005\nintegrator = "rk4"'), None,
     "base.time.integrator", "must be one of 'midpoint', 'adams_bashforth3'"),
    ("range-min-over-max", GOOD + edit("bodies = 2", "bodies = [3, 1]", BODY), None, "placement.bodies",
     "range [3, 1] has min > max"),
    ("placement-cannot-fit", GOOD + edit("bodies = 2", "bodies = 60", BODY), None, "placement.bodies",
     "placed only"),
    ("lateral-too-close-to-wall", GOOD + BODY + "lateral_position = 0.95\n", None, "placement.lateral_position",
     "needs r/R <= "),
    ("cylinder-in-a-pipe", GOOD + edit('shape = "sphere"', 'shape = "cylinder"', BODY), None, "base.body.shape",
     "a cylinder spans the periodic depth of a channel domain only"),
    ("body-start-unknown", GOOD + edit('radius_ratio = 0.25', 'radius_ratio = 0.25\nstart = "still"', BODY), None,
     "base.body.start", "must be one of 'with_fluid', 'at_rest'"),
    ("body-without-placement", GOOD + BODY.split("[placement]")[0], None, "placement", "is required when base.body is given"),
    ("per-body-radius-without-body", edit("markers_across = 16", "markers_per_body_radius = 4"), None,
     "base.markers_per_body_radius", "needs a [base.body]"),
    ("zip-unequal", GOOD + '\n[sweep]\nmode = "zip"\nbase.reynolds = [1.0, 2.0]\nbase.fluid.viscosity = [1e-3]\n',
     None, "sweep.mode", "zip needs lists of equal length"),
    ("sweep-outside-base", GOOD + "\n[sweep]\ncampaign.seed = [1, 2]\n", None, "sweep.campaign.seed",
     "a swept key is a dotted key under base or placement"),
    ("sweep-bad-value", GOOD + "\n[sweep]\nbase.reynolds = [1.0, -1.0]\n", None, "sweep.base.reynolds[1]",
     "must be a number > 0"),
    ("sweep-unknown-key", GOOD + "\n[sweep]\nbase.reynols = [1.0, 2.0]\n", None, "sweep.base.reynols[0]", "unknown key"),
    ("scale-bad-value", GOOD + "\n[scale.ci]\nbase.time.end_time = -1.0\n", "ci", "scale.ci.base.time.end_time",
     "must be a number > 0"),
    ("scale-missing", GOOD + "\n[scale.ci]\ncampaign.replicas = 1\n", "gpu", "scale.gpu",
     "no such scale table (--scale gpu); the file defines: ci"),
    ("typo-in-a-scale-not-asked-for", GOOD + "\n[scale.paper]\nbase.reynold = 2.0\n", None, "scale.paper.base.reynold",
     "unknown key"),
    ("scale-of-a-scale", GOOD + "\n[scale.ci]\nscale.gpu.campaign.replicas = 1\n", "ci", "scale.ci.scale",
     "a scale overrides only campaign, base, sweep, placement, analysis (and may name the scale it extends)"),
    ("extends-unknown", GOOD + '\n[scale.ci]\nextends = "gpu"\n', "ci", "scale.ci.extends",
     "must name another scale table of the file (it defines: none)"),
    ("extends-not-a-name", GOOD + "\n[scale.gpu]\n[scale.ci]\nextends = 3\n", "ci", "scale.ci.extends",
     "must name another scale table of the file (it defines: gpu)"),
    ("extends-itself", GOOD + '\n[scale.ci]\nextends = "ci"\n', "ci", "scale.ci.extends",
     "scales may not extend themselves, directly or in a cycle (ci -> ci)"),
    ("extends-in-a-cycle", GOOD + '\n[scale.a]\nextends = "b"\n[scale.b]\nextends = "a"\n', "a", "scale.a.extends",
     "in a cycle (b -> a -> b)"),
    ("error-in-an-extended-scale", GOOD + "\n[scale.gpu]\nbase.time.end_time = -1.0\n[scale.ci]\nextends = \"gpu\"\n"
     "campaign.replicas = 1\n", "ci", "scale.gpu.base.time.end_time", "must be a number > 0"),
    ("inherited-key-made-invalid", GOOD + BODY + "\n[scale.gpu]\nplacement.lateral_position = 0.6\n[scale.ci]\n"
     'extends = "gpu"\nbase.body.radius_ratio = 0.45\nplacement.bodies = 1\n', "ci", "scale.gpu.placement.lateral_position",
     "needs r/R <= "),
    ("analysis-figure", GOOD + '\n[analysis]\nfigures = ["histogram"]\n', None, "analysis.figures",
     "must be a list of figure names"),
    ("analysis-parameter-not-swept", GOOD + '\n[analysis]\nparameter = "base.reynolds"\n', None, "analysis.parameter",
     "must be one of the swept keys (none)"),
]


@pytest.mark.parametrize("text, scale, key, rule", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_file_names_file_key_and_rule(tmp_path, text, scale, key, rule):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CampaignError) as err:
        expand(load_campaign(path, scale))
    message = str(err.value)
    prefix = f"{path}: {key}: " if key else f"{path}: "
    assert message.startswith(prefix), message
    assert rule in message, message
    assert err.value.key == key


def test_the_good_file_is_good(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(GOOD + BODY, encoding="utf-8")
    assert len(expand(load_campaign(path))) == 2


def test_fluid_kernel_reaches_the_solver_config(tmp_path):
    path = tmp_path / "wendland.toml"
    path.write_text(GOOD + '\n[base.fluid]\nkernel = "wendland_c2"\n', encoding="utf-8")
    assert {run.config.fluid.kernel for run in expand(load_campaign(path))} == {"wendland_c2"}


def test_pinch_run_of_a_bad_file_runs_nothing(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(edit("replicas = 2", "replicas = -2"), encoding="utf-8")
    proc = pinch("run", str(path), "--root", str(tmp_path / "store"))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert f"pinch: error: {path}: campaign.replicas: must be a whole number >= 1 (got -2)" in err
    assert not (tmp_path / "store").exists()


def test_campaign_schema_accepts_exactly_the_analysis_settings():
    """The campaign file's [analysis] check (ensemble.schema, which must not import analysis at load)
    and the analysis settings it feeds list the same figures and the same keys."""
    import dataclasses

    from analysis.settings import FIGURES, AnalysisSettings
    from ensemble import schema

    assert schema.FIGURES == FIGURES
    good = {"lift_window": 0.5, "equilibrium_window": 0.25, "figures": list(FIGURES)}
    assert set(good) <= {f.name for f in dataclasses.fields(AnalysisSettings)}
    checked = schema._parse_analysis(good, "f.toml", lambda key: key, ())
    assert checked == good
    with pytest.raises(CampaignError, match="lift_window"):
        schema._parse_analysis({"lift_window": 1.5}, "f.toml", lambda key: key, ())
