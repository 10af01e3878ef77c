"""build_report on synthetic campaign stores: the HTML, the PNGs and metrics.json exist and agree."""

import base64
import json
import re

import numpy as np
import pytest

from reports import build_report
from reports.html import number

from tests.analysis.synthetic import mean_velocity, migrating, run_dataset, write_campaign

from .campaigns import channel, fluid_only, held, pipe_sweep


def formatted_numbers(value, found=None) -> set[str]:
    """Every number in the metrics as the page prints it (and the numeric tokens of those strings)."""
    found = set() if found is None else found
    if isinstance(value, dict):
        for v in value.values():
            formatted_numbers(v, found)
    elif isinstance(value, list):
        for v in value:
            formatted_numbers(v, found)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        found.add(number(value))
    return found


NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[+-]?\d+)?")


def numbers_on_page(page: str) -> list[str]:
    cells = re.findall(r'<td class="num">(.*?)</td>', page, flags=re.S)
    return [token for cell in cells for token in NUMBER.findall(re.sub(r"<[^>]+>", "", cell))]


def check_agreement(out, report, expected_figures):
    page = report.read_text(encoding="utf-8")
    metrics = json.loads((out / "metrics.json").read_text(), parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert set(metrics["figures"]) == set(expected_figures)
    for name, relative in metrics["figures"].items():
        image = (out / relative).read_bytes()
        assert image.startswith(b"\x89PNG") and len(image) > 10_000
        assert base64.b64encode(image).decode() in page, f"{name} is not embedded as written"
    shown = numbers_on_page(page)
    assert shown, "no numeric cells on the page"
    known = formatted_numbers(metrics)
    assert not [n for n in shown if n not in known], "numbers on the page that metrics.json does not hold"
    return page, metrics


def test_pipe_sweep_report(tmp_path):
    out = tmp_path / "report"
    report = build_report(pipe_sweep(tmp_path), out)
    assert report == out / "report.html"
    page, metrics = check_agreement(out, report, ["trajectories", "distributions", "band_width", "stable_position",
                                                  "velocity_profile"])
    p = metrics["provenance"]
    assert (p["runs_expected"], p["runs_collected"], p["runs_failed"]) == (17, 16, 1)
    assert "density deviation 0.21" in next(iter(p["failed_runs"].values()))
    assert p["gpu_hours"] == pytest.approx(17.0) and p["devices"] == {"NVIDIA H100 80GB HBM3": 16}
    assert p["campaign_file_sha256"] and p["report_versions"]["numpy"]
    low, high = metrics["equilibrium"]["groups"]
    assert [round(a["position"], 2) for a in low["annuli"]] == [0.6]
    assert [round(a["position"], 2) for a in high["annuli"]] == [0.45, 0.7]
    segre = [c for c in metrics["comparisons"]["equilibrium"] if c["reference"] == "segre_silberberg_equilibrium"]
    assert [c["group"] for c in segre] == [60.0] and segre[0]["inside"]
    matas = [c for c in metrics["comparisons"]["inner_annulus"] if c["label"].startswith("Matas") and c["applies"]]
    assert [(c["group"], c["agrees"]) for c in matas] == [(60.0, True), (800.0, True)]
    assert [s["label"] for s in metrics["distributions"]["groups"][0]["sections"]] == \
        ["L = 0", "L = 0.08", "L = 0.16", "L = 0.32", "L = 0.69"]
    for text in ("Segre &amp; Silberberg 1961", "Failed runs", "GPU-hours", "Stable positions", "Not compared"):
        assert text in page
    assert "lift" not in metrics and "Lift profile" not in page


def test_channel_report_compares_with_table_2(tmp_path):
    out = tmp_path / "report"
    page, metrics = check_agreement(out, build_report(channel(tmp_path), out),
                                    ["trajectories", "distributions", "band_width", "velocity_profile"])
    rows = metrics["comparisons"]["equilibrium"]
    assert {c["label"] for c in rows} == {"Inamuro et al. 2000 (LBM)", "Pan & Glowinski 2002 (DLM/FDM)",
                                          "Pazouki & Negrut (LL SPH)"}
    assert all(c["figure_or_table"] == "Table 2" for c in rows)
    ll = sorted(c["simulated"] for c in rows if c["label"].startswith("Pazouki"))
    assert ll == [pytest.approx(0.2785, abs=2e-3), pytest.approx(0.7215, abs=2e-3)]
    assert metrics["comparisons"]["shown_in_figures"][0]["reference"] == "pan_glowinski_2002_cylinder_trajectory"
    # of the twelve releases, only 0.3949 lies within 0.01 of Pan & Glowinski's start (0.4): that cylinder alone is
    # compared with their trajectory, all the way along it (it travels further than the digitised 40 w)
    [trajectory] = metrics["comparisons"]["trajectory"]
    assert trajectory["release"] == pytest.approx(0.3949, abs=1e-4) and not trajectory["mirrored"]
    assert trajectory["covered"] == 1.0 and "Trajectories</h3>" in page
    assert [s["kind"] for s in metrics["distributions"]["groups"][0]["sections"]] == ["time", "time"]


def test_fluid_only_report_shows_velocity_profiles(tmp_path):
    out = tmp_path / "report"
    page, metrics = check_agreement(out, build_report(fluid_only(tmp_path), out), ["velocity_profile"])
    assert "distributions" not in metrics and "Radial distributions" not in page
    assert [round(e["relative_l2_error"], 2) for e in metrics["velocity_profile"]["runs"]] == [0.01, 0.01]
    assert all(abs(e["flow_rate_ratio"] - 1) < 0.01 for e in metrics["velocity_profile"]["runs"])  # 1% noise, no body
    assert [g["value"] for g in metrics["velocity_profile"]["groups"]] == [5e-05, 1e-04]


def test_held_bodies_give_a_lift_profile_and_no_stable_positions_of_their_own(tmp_path):
    """Spheres held at seven r/R, rotating or not: the lift figure and section, a stable crossing per
    motion near where the synthetic lift vanishes, and no distributions of positions the solver imposed."""
    out = tmp_path / "report"
    page, metrics = check_agreement(out, build_report(held(tmp_path), out),
                                    ["trajectories", "velocity_profile", "lift_profile"])
    assert (out / "figures" / "lift_profile.png").is_file()
    assert "distributions" not in metrics and "Radial distributions" not in page
    lift = metrics["lift"]
    assert len(lift["profile"]) == 14 and lift["window"] == 0.5 and lift["lateral"] == "r/R"
    crossings = {c["motion"]: c for c in lift["crossings"]}
    assert crossings["lateral_held"]["position"] == pytest.approx(0.62, abs=0.01)
    assert crossings["lateral_held_no_rotation"]["position"] == pytest.approx(0.55, abs=0.01)
    assert all(c["stable"] for c in crossings.values()) and len(lift["crossings"]) == 2
    assert any("held at their lateral position" in note for note in metrics["notes"])
    for text in ("Lift profile", "Sign changes", "Held bodies"):
        assert text in page


def test_slip_and_spin_of_moving_bodies_against_the_undisturbed_flow(tmp_path):
    """Three spheres a run at r/R 0.4, 0.6, 0.7: a free one moving and turning with the fluid at its centre (slip and
    spin 1), one not rotating (spin 0) and one fixed, which the section leaves out; per body and per motion, with
    the numbers on the page those of metrics.json. A sweep of about 70 bodies shows the medians alone."""
    from analysis import undisturbed_flow

    times = np.linspace(0.0, 0.4, 21)
    runs = []
    for seed in (1, 2):
        lateral = np.tile([0.4, 0.6, 0.7], (len(times), 1))
        travel = np.cumsum(np.full_like(lateral, 1e-4), axis=0)
        ds = run_dataset(times, lateral, travel, motions=["free", "no_rotation", "fixed"], seed=seed)
        flow = undisturbed_flow(ds).isel(run=0)
        velocity, omega = ds["body_velocity"].values.copy(), ds["body_angular_velocity"].values.copy()
        velocity[:, :2, 0] = flow["velocity"].values[:, :2]
        omega[:, 0] = flow["half_vorticity"].values[:, 0]
        ds["body_velocity"] = ds["body_velocity"].copy(data=velocity)
        ds["body_angular_velocity"] = ds["body_angular_velocity"].copy(data=omega)
        runs.append({"dataset": ds})
    out = tmp_path / "report"
    page, metrics = check_agreement(out, build_report(write_campaign(tmp_path, runs, name="moving", analysis={
        "figures": ["trajectories", "velocity_profile"], "resamples": 200}), out),
                                    ["trajectories", "velocity_profile"])
    bodies = metrics["motion"]["bodies"]
    assert [(b["body"], b["motion"]) for b in bodies] == [(0, "free"), (1, "no_rotation")] * 2
    assert [b["slip_ratio"] for b in bodies] == pytest.approx([1.0] * 4)
    assert [b["spin_ratio"] for b in bodies] == pytest.approx([1.0, 0.0] * 2)
    assert [b["lateral_position"] for b in bodies] == pytest.approx([0.4, 0.6] * 2)
    groups = {g["motion"]: g for g in metrics["motion"]["groups"]}
    assert groups["free"]["bodies"] == 2 and groups["free"]["shape"] == "sphere"
    assert 0.98 < groups["free"]["faxen_slip_ratio"] < 1 and 0.9 < groups["no_rotation"]["inertial_spin_ratio"] < 1
    assert "Slip and spin" in page and "Meibohm" in page and "<h3>Bodies</h3>" in page

    sweep_out = tmp_path / "sweep"
    sweep_page, sweep = check_agreement(sweep_out, build_report(pipe_sweep(tmp_path / "s"), sweep_out),
                                        ["trajectories", "distributions", "band_width", "stable_position",
                                         "velocity_profile"])
    assert len(sweep["motion"]["bodies"]) > 24 and "<h3>Bodies</h3>" not in sweep_page
    assert sum(g["bodies"] for g in sweep["motion"]["groups"]) == len(sweep["motion"]["bodies"])


def test_user_reference_csv_is_compared_and_cited(tmp_path):
    curve = tmp_path / "segre_L069.csv"
    rows = "\n".join(f"distribution,digitised S&S,0.69,{x:.2f},{d},area_density,My digitisation of S&S 1962,"
                     f"Fig. 5,WebPlotDigitizer by hand" for x, d in ((0.5, 0.0), (0.55, 1.0), (0.6, 8.0), (0.65, 1.0), (0.7, 0.0)))
    curve.write_text("kind,label,L,r_over_R,density,normalisation,source,figure_or_table,digitised_how\n" + rows + "\n")
    out = tmp_path / "report"
    build_report(pipe_sweep(tmp_path), out, references=[curve])
    metrics = json.loads((out / "metrics.json").read_text())
    compared = metrics["comparisons"]["distribution"]
    assert [(c["group"], c["section_label"]) for c in compared] == [(60.0, "L = 0.69"), (800.0, "L = 0.69")]
    assert compared[0]["distance"] < 0.3 < compared[1]["distance"]   # Re 60 piles up at 0.6 as the curve does
    assert "My digitisation of S&amp;S 1962" in (out / "report.html").read_text()


def test_batched_runs_share_their_batch_wall_time(tmp_path):
    """A run of a batch of 4 reports the batch's wall time; it counts a quarter of it."""
    import json

    from reports.provenance import provenance
    from analysis.collect import collect

    campaign = pipe_sweep(tmp_path)
    for status_file in (campaign / "runs").glob("*/status.json"):
        status = json.loads(status_file.read_text())
        status["batch_size"] = 4
        status_file.write_text(json.dumps(status))
    assert provenance(campaign, collect(campaign))["gpu_hours"] == pytest.approx(17.0 / 4)



def test_a_band_that_misses_its_estimate_is_drawn_as_it_is(tmp_path):
    """A bootstrap of two runs can put the band's edge below its estimate by round-off (seen in a
    gpu-scale sphere_size report: estimate 0.4932, high 0.49319999999999997); the stable-position
    figure draws such a band instead of failing."""
    import dataclasses

    from analysis import collect, read_manifest, settings_from_table
    from reports import figures
    from reports.metrics import analyse

    campaign = pipe_sweep(tmp_path, replicas=3)
    results = analyse(collect(campaign), settings_from_table(read_manifest(campaign).get("analysis")), [])
    value, equilibrium, conditions = results.groups[0]
    outer = equilibrium.annuli[-1]
    missing = dataclasses.replace(outer, position_high=float(np.nextafter(outer.position, 0.0)), position_low=outer.position - 0.01)
    results.groups[0] = (value, dataclasses.replace(equilibrium, annuli=equilibrium.annuli[:-1] + (missing,)), conditions)
    image = figures.png(figures.draw(figures.stable_position, results))
    assert image.startswith(b"\x89PNG")


@pytest.mark.parametrize("parameter, key", [("base.body.radius_ratio", "size_ratio"),
                                            ("base.length_in_body_radii", "distance_ratio"),
                                            ("base.reynolds", "reynolds"), ("placement.lateral_position", None)])
def test_swept_campaign_keys_map_onto_the_run_conditions_references_are_tabulated_by(parameter, key):
    """sphere_size sweeps a/R as radius_ratio and interparticle_distance d/a as length_in_body_radii:
    their stable-position figures label the axis and draw Table 4 (or any a/R table) against them."""
    from reports import figures

    assert figures._parameter_key(parameter) == key


def test_a_sweep_key_with_one_value_is_not_a_swept_parameter():
    """cylinder_2d's gpu_period sweeps the period over three values at one release position: the
    period is the parameter of its figures; two keys of several values each need analysis.parameter."""
    import xarray as xr

    from analysis import AnalysisSettings
    from reports.metrics import choose_parameter

    def collection(release, period):
        return xr.Dataset(coords={"placement.lateral_position": ("run", release), "base.length_in_body_radii": ("run", period)},
                          attrs={"parameters": json.dumps(["placement.lateral_position", "base.length_in_body_radii"])})

    assert choose_parameter(collection([0.16] * 3, [8.0, 16.0, 32.0]), AnalysisSettings()) == \
        ("base.length_in_body_radii", [])
    parameter, notes = choose_parameter(collection([0.16, 0.84, 0.16], [8.0, 16.0, 32.0]), AnalysisSettings())
    assert parameter is None and "several swept parameters" in notes[0]


def test_flow_rate_ratio_weights_a_pipe_by_radius(tmp_path):
    """A pipe run whose profile is the laminar one scaled by 0.9 has a flow-rate ratio of 0.9; with
    only its innermost bin emptied of flow, 1 - r_0 u_0 / sum r_i u_i (the flux through annuli)."""
    from analysis import collect

    from reports.metrics import velocity_errors

    from tests.analysis.synthetic import run_dataset, write_campaign

    scaled = run_dataset(np.linspace(0, 1, 5), seed=1)
    scaled["velocity_profile"] = 0.9 * scaled["analytic_velocity_profile"]
    hollow = run_dataset(np.linspace(0, 1, 5), seed=2)
    hollow["velocity_profile"] = hollow["analytic_velocity_profile"].copy()
    hollow["velocity_profile"][:, 0] = 0.0
    ds = collect(write_campaign(tmp_path, [{"dataset": scaled, "parameters": {}}, {"dataset": hollow, "parameters": {}}]))
    first, second = velocity_errors(ds)
    assert first["flow_rate_ratio"] == pytest.approx(0.9)
    r, u = hollow["profile_coordinate"].values, hollow["analytic_velocity_profile"].values[-1]
    assert second["flow_rate_ratio"] == pytest.approx(1 - r[0] * u[0] / np.sum(r * u))


def test_flow_rate_ratio_is_the_sampled_bulk_velocity_where_the_run_has_one(tmp_path):
    """A run that sampled its bulk velocity (solver.driving) reports it over V as the flow-rate
    ratio, whatever its binned profile says, and the mean driving acceleration over its second half
    over the starting one as the drive ratio; a run without them falls back to the profile's flux."""
    from analysis import collect

    from reports.metrics import velocity_errors

    from tests.analysis.synthetic import run_dataset, write_campaign

    times = np.linspace(0, 1, 5)
    held = run_dataset(times, seed=1)
    held["velocity_profile"] = 0.9 * held["analytic_velocity_profile"]
    mean, force = held.attrs["mean_velocity"], 2.0e-3
    held.attrs["body_force_x"] = force
    held["bulk_velocity"] = ("time", np.full(len(times), 0.98 * mean))
    held["drive_acceleration"] = ("time", force * np.array([1.0, 1.0, 1.4, 1.6, 1.8]))
    plain = run_dataset(times, seed=2)
    plain["velocity_profile"] = 0.9 * plain["analytic_velocity_profile"]
    ds = collect(write_campaign(tmp_path, [{"dataset": held, "parameters": {}}, {"dataset": plain, "parameters": {}}]))
    first, second = velocity_errors(ds)
    assert first["flow_rate_ratio"] == pytest.approx(0.98)
    assert first["drive_ratio"] == pytest.approx(1.6)
    assert second["flow_rate_ratio"] == pytest.approx(0.9)
    assert np.isnan(second["drive_ratio"])


def test_a_run_that_diverged_enters_on_request_with_a_note_and_its_error(tmp_path):
    times = np.linspace(0.0, 4.0, 17)
    V = mean_velocity()
    lateral, travel = migrating(times, np.array([0.8]), 0.6, 1.0, V)
    broken = run_dataset(times[:9], lateral[:9], travel[:9], seed=2)
    broken.attrs["config_json"] = json.dumps({"time": {"end_time": float(times[-1])}})
    runs = [{"dataset": run_dataset(times, lateral, travel, seed=1)},
            {"dataset": None, "diverged": broken, "state": "failed",
             "error": "SimulationDiverged: simulation diverged at t = 2 s (step 900): non-finite density"}]
    store = write_campaign(tmp_path, runs, name="diverging", analysis={"resamples": 200})
    plain = json.loads((build_report(store, tmp_path / "plain").parent / "metrics.json").read_text())
    assert plain["provenance"]["runs_collected"] == 1 and not plain["provenance"]["diverged_runs"]
    out = tmp_path / "with"
    page = build_report(store, out, diverged=True).read_text()
    metrics = json.loads((out / "metrics.json").read_text())
    broken_id = json.loads((store / "manifest.json").read_text())["runs"][1]["id"]
    p = metrics["provenance"]
    assert (p["runs_collected"], p["runs_failed"], p["diverged_runs"]) == (2, 1, [broken_id])
    assert any(note.startswith(f"runs that diverged, collected up to the divergence: {broken_id} to t*")
               for note in metrics["notes"])
    assert "step 900" in page and "Diverged, collected up to the divergence" in page
    assert (out / "data" / "runs" / broken_id / "diverged.nc").is_file()
