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
