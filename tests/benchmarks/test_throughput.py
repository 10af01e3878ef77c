"""benchmarks/throughput.py's timing of the step's phases, on a tiny pipe here (on the GPU it runs
for pipe:1e6 only, so a call that breaks it would otherwise first fail there)."""

import sys
from pathlib import Path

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
