"""Synthetic campaign stores for report tests: a pipe Re sweep with an inner annulus, a channel, a fluid-only run,
spheres held at swept radial positions."""

from __future__ import annotations

import numpy as np

from tests.analysis.synthetic import held_run, mean_velocity, migrating, run_dataset, uniform_disc, write_campaign


def pipe_sweep(root, *, replicas=8, analysis=None):
    """Re 60: every body settles at r/R = 0.6; Re 800: 70% at 0.7, 30% on an inner annulus at 0.45; settled by the
    report's criterion (analysis.equilibrium). One failed run."""
    rng = np.random.default_rng(60)
    runs = []
    for reynolds in (60.0, 800.0):
        V = mean_velocity(reynolds=reynolds)
        times = np.linspace(0.0, 24.0 * 60 / reynolds, 49)
        for i in range(replicas):
            bodies = int(rng.integers(1, 9))
            start = uniform_disc(rng, bodies, 0.88)
            target = np.full(bodies, 0.6) if reynolds < 100 else np.where(rng.uniform(size=bodies) < 0.3, 0.45, 0.7)
            lateral, travel = migrating(times, start, target, times[-1] / 6, V)
            lateral = lateral + rng.normal(0, 0.001, lateral.shape)  # settled by the report's drift criterion (0.005)
            runs.append({"dataset": run_dataset(times, lateral, travel, reynolds=reynolds, seed=len(runs)),
                         "parameters": {"base.reynolds": reynolds}})
    runs.append({"dataset": None, "state": "failed", "error": "SimulationDiverged: density deviation 0.21 at t = 0.3 s",
                 "parameters": {"base.reynolds": 800.0}})
    table = {"resamples": 200, "bins": 20, "reference": ["segre_silberberg_equilibrium", "inner_annulus_onset"]}
    return write_campaign(root, runs, name="pipe_sweep", parameters=["base.reynolds"], analysis=table | (analysis or {}))


def channel(root, *, replicas=6):
    """2D cylinders (a/w = 0.125) at channel Re 102 (Re_c = 12.75) settling at y/w = 0.2785 or 0.7215 (the paper's Table 2)."""
    rng = np.random.default_rng(12)
    runs = []
    V = mean_velocity(domain="channel", width=2e-3, reynolds=102.0)
    times = np.linspace(0.0, 12.0, 41)
    for i in range(replicas):
        start = rng.uniform(0.15, 0.85, 2)
        target = np.where(start < 0.5, 0.2785, 0.7215)
        lateral, travel = migrating(times, start, target, 2.0, V, domain="channel")
        runs.append({"dataset": run_dataset(times, lateral, travel, domain="channel", width=2e-3, body_radius=2.5e-4,
                                            reynolds=102.0, shapes="cylinder", seed=i), "parameters": {}})
    return write_campaign(root, runs, name="channel", analysis={"resamples": 200, "bins": 20})


def fluid_only(root):
    """Two start-up channel runs without bodies: the report shows velocity profiles only."""
    times = np.linspace(0.0, 2.0, 11)
    runs = [{"dataset": run_dataset(times, domain="channel", width=2e-3, reynolds=1.0, seed=i),
             "parameters": {"base.spacing": s}} for i, s in enumerate((1e-4, 5e-5))]
    return write_campaign(root, runs, name="poiseuille", parameters=["base.spacing"])



def held(root):
    """One sphere a run held at r/R 0.3 ... 0.85, rotating (lift zero at 0.62) or not (zero at 0.55), Re 60."""
    rng = np.random.default_rng(5)
    times = np.linspace(0.0, 0.5, 201)
    runs = []
    for motion, crossing in (("lateral_held", 0.62), ("lateral_held_no_rotation", 0.55)):
        for position in (0.3, 0.45, 0.55, 0.6, 0.65, 0.75, 0.85):
            lift = 4.0 * (crossing - position) * position + rng.normal(0, 0.05, (len(times), 1))
            runs.append({"dataset": held_run(times, [position], lift, motion=motion, seed=len(runs)),
                         "parameters": {"base.body.motion": motion, "placement.lateral_position": position}})
    return write_campaign(root, runs, name="held", parameters=["placement.lateral_position", "base.body.motion"],
                          analysis={"parameter": "base.body.motion", "lift_window": 0.5})
