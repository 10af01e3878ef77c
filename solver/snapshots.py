"""VTK snapshots of a run for ParaView: markers as a point cloud, bodies as points with orientation.

Written through meshio (VTU, XML unstructured grid): ``<prefix>_markers_<k>.vtu`` holds every
marker's position with its velocity, pressure, density and kind (0 fluid, 1 wall, 2 body);
``<prefix>_bodies_<k>.vtu`` each body's centre with its velocity, angular velocity, Euler
parameters (x, y, z, w), semi-axes and force.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_snapshot(sim, directory: str | Path, index: int, prefix: str = "snapshot") -> list[Path]:
    """Writes the current state of ``sim`` (a solver.Simulation) as VTU files; returns their paths."""
    import meshio

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    s = sim.state()
    n = len(s["kind"])
    vertices = [("vertex", np.arange(n).reshape(-1, 1))]
    marker_path = directory / f"{prefix}_markers_{index:05d}.vtu"
    meshio.write(marker_path, meshio.Mesh(
        points=s["x"].astype(np.float64), cells=vertices,
        point_data={"velocity": s["v"].astype(np.float64), "pressure": s["pressure"].astype(np.float64),
                    "density": s["rho"].astype(np.float64), "kind": s["kind"].astype(np.int32)},
        field_data={"time": np.array([sim.time])},
    ))
    paths = [marker_path]
    if sim.bodies:
        b = sim.bodies.sample()
        count = sim.bodies.count
        body_path = directory / f"{prefix}_bodies_{index:05d}.vtu"
        meshio.write(body_path, meshio.Mesh(
            points=b["position"], cells=[("vertex", np.arange(count).reshape(-1, 1))],
            point_data={"velocity": b["velocity"], "angular_velocity": b["angular_velocity"],
                        "orientation": b["quaternion"], "force": b["force"],
                        "radii": np.array([body.radii for body in sim.config.bodies], dtype=np.float64)},
            field_data={"time": np.array([sim.time])},
        ))
        paths.append(body_path)
    return paths


class SnapshotWriter:
    """Observer for ``Simulation.run`` that writes a snapshot at each of ``times`` [s].

    The times must be sample times of the run (multiples of time.sample_interval, or the end time).
    """

    def __init__(self, directory: str | Path, times, config):
        interval, end = config.time.sample_interval, config.time.end_time
        for t in times:
            on_grid = abs(t / interval - round(t / interval)) < 1e-9 or abs(t - end) < 1e-9 * end
            if not (0 <= t <= end and on_grid):
                raise ValueError(f"snapshot time {t:g} s: must be a sample time (a multiple of "
                                 f"time.sample_interval = {interval:g} s, or the end time {end:g} s)")
        self.directory = Path(directory)
        self.times = sorted(times)
        self.written: list[Path] = []

    def __call__(self, sim) -> None:
        for k, t in enumerate(self.times):
            if abs(sim.time - t) <= 1e-9 * max(1.0, t):
                self.written += write_snapshot(sim, self.directory, k)
