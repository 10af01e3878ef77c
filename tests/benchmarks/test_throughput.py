"""benchmarks/throughput.py's timing of the step's phases, on a tiny pipe here (on the GPU it runs
for pipe:1e6 only, so a call that breaks it would otherwise first fail there)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import throughput  # noqa: E402


def test_every_phase_of_the_step_is_timed(device):
    from solver import BatchedSimulation

    sim = BatchedSimulation(throughput.configs_of("pipe:2e3"), device=device)
    sim.step()
    phases = throughput.phases(sim, repeats=1)
    assert set(phases) >= {"sort (per step)", "boundary extrapolation (per stage)", "advance (per stage)",
                           "rates: boundary + XSPH + continuity/momentum (per stage)"}
    assert all(ms > 0 for ms in phases.values())


def test_both_schemes_in_one_table_that_pinch_estimate_reads_per_scheme(tmp_path):
    """--integrator midpoint,adams_bashforth3 times every case with each scheme into one JSON, from
    which pinch estimate costs each scheme's runs at its own rate (a midpoint step holds two
    evaluations, so per evaluation it need not run at the one-evaluation scheme's rate)."""
    import json

    from ensemble.estimate import measured_rate

    out = tmp_path / "throughput.json"
    assert throughput.main(["--device", "cpu", "--cases", "pipe:2e3", "--steps", "3",
                            "--integrator", "midpoint,adams_bashforth3", "--out", str(out)]) == 0
    results = json.loads(out.read_text())["results"]
    assert [r["integrator"] for r in results] == ["midpoint", "adams_bashforth3"]
    assert results[0]["markers"] == results[1]["markers"]
    rate = measured_rate(out)
    for r in results:
        assert rate.at(r["markers"], r["integrator"]) == pytest.approx(r["marker_evaluations_per_s"], rel=1e-12)


def test_kernels_side_by_side_are_recorded_and_the_estimate_takes_the_default_ones(tmp_path):
    """--kernel cubic_spline,wendland_c2 times each case with each kernel; pinch estimate reads only
    the default kernel's rows (campaigns of the other kernel are costed at the spline's rate)."""
    import json

    from ensemble.estimate import measured_rate

    out = tmp_path / "throughput.json"
    assert throughput.main(["--device", "cpu", "--cases", "pipe:2e3", "--steps", "3",
                            "--kernel", "cubic_spline,wendland_c2", "--out", str(out)]) == 0
    results = json.loads(out.read_text())["results"]
    assert [r["kernel"] for r in results] == ["cubic_spline", "wendland_c2"]
    assert results[0]["markers"] == results[1]["markers"]
    spline = results[0]
    assert measured_rate(out).at(spline["markers"], "midpoint") == pytest.approx(spline["marker_evaluations_per_s"],
                                                                              rel=1e-12)


def test_a_campaign_is_timed_once_as_its_runs_step_and_the_estimate_leaves_it_out(tmp_path):
    """campaign:FILE:SCALE times the campaign's runs in one batch with the campaign's own scheme and
    kernel, whatever --integrator and --kernel say (once, not once per variant); pinch estimate's
    rate takes only the size benchmarks."""
    import json

    from ensemble.estimate import measured_rate
    from ensemble.expand import expand
    from ensemble.schema import load_campaign

    campaign = Path(__file__).resolve().parents[2] / "campaigns" / "cylinder_2d.toml"
    runs = expand(load_campaign(campaign, "ci"))
    out = tmp_path / "throughput.json"
    assert throughput.main(["--device", "cpu", "--cases", f"campaign:{campaign}:ci,pipe:2e3", "--steps", "2",
                            "--integrator", "adams_bashforth3", "--kernel", "cubic_spline,wendland_c2",
                            "--out", str(out)]) == 0
    results = json.loads(out.read_text())["results"]
    assert [r["case"].split(":")[0] for r in results] == ["campaign", "pipe", "pipe"]
    timed = results[0]
    assert timed["replicas"] == len(runs)
    assert timed["integrator"] == runs[0].config.time.integrator != "adams_bashforth3"
    assert timed["kernel"] == runs[0].config.fluid.kernel
    pipe = results[1]
    rate = measured_rate(out)
    assert rate.at(timed["markers"], "adams_bashforth3") == pytest.approx(pipe["marker_evaluations_per_s"], rel=1e-12)
    assert not rate.measured_with("midpoint")


def test_courant_variants_change_the_simulated_time_per_step_and_the_estimate_reads_the_default_ones(tmp_path):
    """--courant 0.25,0.6 times each case at each acoustic safety factor: the step is 0.6 / 0.25 times
    as long (the acoustic limit sets it) and the JSON names C; pinch estimate takes the default C's
    rows only, since a step's cost does not depend on its length."""
    import json

    from ensemble.estimate import measured_rate

    out = tmp_path / "throughput.json"
    assert throughput.main(["--device", "cpu", "--cases", "pipe:2e3", "--steps", "2",
                            "--integrator", "adams_bashforth3", "--courant", "0.25,0.6", "--out", str(out)]) == 0
    results = json.loads(out.read_text())["results"]
    assert [r["courant"] for r in results] == [0.25, 0.6]
    assert results[1]["time_step_s"] / results[0]["time_step_s"] == pytest.approx(0.6 / 0.25, rel=1e-4)  # steps land on samples
    default = results[0]
    assert measured_rate(out).at(default["markers"], "adams_bashforth3") == pytest.approx(
        default["marker_evaluations_per_s"], rel=1e-12)
