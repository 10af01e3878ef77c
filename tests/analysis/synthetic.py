"""Synthetic run datasets and campaign stores in the docs/data-format.md layout, with known truth.

Physical defaults are the paper's Table 3 (a = 0.4 mm, R = 5.6 mm, rho = 1180 kg/m^3,
mu = 0.05 Pa s, Re = 60). Trajectories are given (lateral position and travel per sample) or made
by ``migrating``: an exponential approach to an equilibrium, travelling with the laminar velocity.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import xarray as xr

TABLE3 = dict(radius=5.6e-3, body_radius=4e-4, density=1180.0, viscosity=0.05, reynolds=60.0)


def mean_velocity(*, domain="pipe", radius=TABLE3["radius"], width=2e-3, density=TABLE3["density"],
                  viscosity=TABLE3["viscosity"], reynolds=TABLE3["reynolds"]) -> float:
    """V from Re = rho V D / mu (pipe, D = 2R) or rho V w / mu (channel)."""
    length = 2 * radius if domain == "pipe" else width
    return reynolds * viscosity / (density * length)


def laminar_velocity(lateral, mean, domain="pipe"):
    """Steady laminar x-velocity at r/R (pipe: 2V(1 - s^2)) or y/w (channel: 6V s(1 - s)) [m/s]."""
    lateral = np.asarray(lateral, float)
    return 2 * mean * (1 - lateral**2) if domain == "pipe" else 6 * mean * lateral * (1 - lateral)


def migrating(times, initial, equilibrium, timescale, mean, domain="pipe"):
    """(lateral, travel), each (time, body): s(t) = s_eq + (s0 - s_eq) exp(-t/tau), travel = int u(s) dt."""
    times = np.asarray(times, float)[:, None]
    initial = np.asarray(initial, float)[None, :]
    equilibrium = np.broadcast_to(np.asarray(equilibrium, float), initial.shape)
    lateral = equilibrium + (initial - equilibrium) * np.exp(-times / timescale)
    u = laminar_velocity(lateral, mean, domain)
    steps = np.diff(times[:, 0])[:, None] * 0.5 * (u[1:] + u[:-1])
    travel = np.concatenate([np.zeros((1, lateral.shape[1])), np.cumsum(steps, axis=0)])
    return lateral, travel


def run_dataset(times, lateral=None, travel=None, *, domain="pipe", radius=TABLE3["radius"], width=2e-3,
                body_radius=TABLE3["body_radius"], density=TABLE3["density"], viscosity=TABLE3["viscosity"],
                reynolds=TABLE3["reynolds"], length=None, shapes=None, motions=None, depth=None, profile_bins=12,
                seed=0) -> xr.Dataset:
    """A run's dataset with every variable and attribute of docs/data-format.md.

    ``lateral`` and ``travel`` are (time, body) arrays (r/R or y/w, and metres); ``None`` makes a
    fluid-only run. ``body_radius`` is a number or a (body, 3) array of semi-axes; ``shapes`` a name or a list of names.
    ``motions`` (a name or a list of names) adds ``body_motion``; without it the run is one written
    before that variable existed. ``depth``: a channel's periodic extent along z [m], the attribute
    the solver writes for channels; a cylinder's lift needs it.
    """
    rng = np.random.default_rng(seed)
    times = np.asarray(times, float)
    scale = radius if domain == "pipe" else width
    length = length if length is not None else 8 * scale
    config = {"seed": seed}
    mean = mean_velocity(domain=domain, radius=radius, width=width, density=density, viscosity=viscosity,
                         reynolds=reynolds)
    centres = (np.arange(profile_bins) + 0.5) / profile_bins
    analytic = np.tile(laminar_velocity(centres, mean, domain), (len(times), 1))
    profile = analytic * (1 + 0.01 * rng.standard_normal(analytic.shape))
    coords = {"time": ("time", times, {"units": "s", "long_name": "simulated time"}),
              "profile_bin": np.arange(profile_bins),
              "profile_coordinate": ("profile_bin", centres * scale, {"units": "m", "long_name": "bin centre"})}
    data = {
        "step": ("time", np.arange(len(times)) * 100, {"units": "1", "long_name": "time steps taken"}),
        "time_step": ("time", np.full(len(times), 1e-5), {"units": "s", "long_name": "time step in use"}),
        "kinetic_energy": ("time", np.linspace(0, 1e-6, len(times)), {"units": "J", "long_name": "kinetic energy"}),
        "max_density_deviation": ("time", np.full(len(times), 1e-3), {"units": "1", "long_name": "max |rho/rho0 - 1|"}),
        "velocity_profile": (("time", "profile_bin"), profile, {"units": "m s-1", "long_name": "mean x-velocity"}),
        "analytic_velocity_profile": (("time", "profile_bin"), analytic, {"units": "m s-1", "long_name": "laminar"}),
    }
    attrs = {"domain_kind": domain, "length": length, "density": density, "viscosity": viscosity,
             "mean_velocity": mean, "reynolds_number": reynolds, "config_json": json.dumps(config),
             "device": "cpu", "device_name": "synthetic", "host": "test", "fluid_markers": 1000,
             "boundary_markers": 200, "steps": 100 * (len(times) - 1), "wall_time": 1.0,
             "marker_evaluations_per_second": 1e7, "warp_version": "1.19.0"}
    attrs["radius" if domain == "pipe" else "width"] = scale
    if depth is not None:
        attrs["depth"] = depth
    if lateral is not None:
        lateral, travel = np.asarray(lateral, float), np.asarray(travel, float)
        bodies = lateral.shape[1]
        angle = rng.uniform(0, 2 * np.pi, bodies)
        position = np.zeros((len(times), bodies, 3))
        position[..., 0] = travel + rng.uniform(0, length, bodies)
        if domain == "pipe":
            position[..., 1] = lateral * radius * np.cos(angle)
            position[..., 2] = lateral * radius * np.sin(angle)
        else:
            position[..., 1] = lateral * width
            position[..., 2] = rng.uniform(0, width, bodies)
        radii = np.full((bodies, 3), body_radius) if np.ndim(body_radius) == 0 else np.asarray(body_radius, float)
        shape_names = shapes if isinstance(shapes, list) else [shapes or "sphere"] * bodies
        zeros3 = np.zeros((len(times), bodies, 3))
        quaternion = np.zeros((len(times), bodies, 4))
        quaternion[..., 3] = 1
        lateral_name = "body_radial_position" if domain == "pipe" else "body_wall_distance"
        coords |= {"body": np.arange(bodies), "component": ["x", "y", "z"], "quaternion_component": ["x", "y", "z", "w"]}
        data |= {
            "body_position": (("time", "body", "component"), position, {"units": "m", "long_name": "centre"}),
            "body_travel": (("time", "body"), travel, {"units": "m", "long_name": "axial travel"}),
            lateral_name: (("time", "body"), lateral, {"units": "1", "long_name": "lateral position"}),
            "body_quaternion": (("time", "body", "quaternion_component"), quaternion, {"units": "1"}),
            "body_velocity": (("time", "body", "component"), zeros3, {"units": "m s-1"}),
            "body_angular_velocity": (("time", "body", "component"), zeros3, {"units": "rad s-1"}),
            "body_force": (("time", "body", "component"), zeros3, {"units": "N"}),
            "body_torque": (("time", "body", "component"), zeros3, {"units": "N m"}),
            "body_radii": (("body", "component"), radii, {"units": "m", "long_name": "semi-axes"}),
            "body_shape": ("body", np.array(shape_names, dtype=object)),
        }
        if motions is not None:
            motion_names = motions if isinstance(motions, list) else [motions] * bodies
            data["body_motion"] = ("body", np.array(motion_names, dtype=object))
        attrs["lateral_variable"] = lateral_name
    return xr.Dataset(data, coords=coords, attrs=attrs)


def held_run(times, positions, lift, *, motion="lateral_held", domain="pipe", shapes=None, seed=0, **options) -> xr.Dataset:
    """A run whose bodies are held at ``positions`` (r/R or y/w) and feel the lift coefficient ``lift`` (time, body).

    The force is outward (pipe: along (0, y, z)/r; channel: away from the centreline) of size
    c_L rho V^2 a^4 / R^2 (R the pipe radius or channel width), for a cylinder c_L rho V^2 a^3 l / w^2
    with l the channel's ``depth``; the bodies travel with the laminar velocity at their position.
    """
    times = np.asarray(times, float)
    positions = np.asarray(positions, float)
    lateral = np.tile(positions, (len(times), 1))
    ds = run_dataset(times, lateral, np.zeros_like(lateral), domain=domain, shapes=shapes, motions=motion, seed=seed,
                     **options)
    V, rho = ds.attrs["mean_velocity"], ds.attrs["density"]
    scale = ds.attrs["radius" if domain == "pipe" else "width"]
    a = float(ds["body_radii"].values[0, 0])
    cylinder = shapes == "cylinder"
    size = a**3 * options["depth"] if cylinder else a**4
    magnitude = np.asarray(lift, float) * rho * V**2 * size / scale**2
    position = ds["body_position"].values
    outward = np.zeros_like(position)
    if domain == "pipe":
        r = np.hypot(position[..., 1], position[..., 2])
        outward[..., 1], outward[..., 2] = position[..., 1] / r, position[..., 2] / r
    else:
        outward[..., 1] = np.where(position[..., 1] >= scale / 2, 1.0, -1.0)
    travel = laminar_velocity(positions, V, domain) * times[:, None]
    position[..., 0] += travel
    ds["body_travel"] = ds["body_travel"].copy(data=travel)
    ds["body_force"] = ds["body_force"].copy(data=magnitude[..., None] * outward)
    return ds


def write_campaign(root, runs: list[dict], *, name="synthetic", parameters=(), analysis=None) -> Path:
    """A campaign store: ``runs`` items hold ``dataset`` (or None), ``parameters``, ``state`` (default "done"), ``error``,
    and ``diverged``: the samples a run that diverged left in its diverged.nc (or None).

    Returns the campaign directory ``root/name``.
    """
    campaign = Path(root) / name
    (campaign / "runs").mkdir(parents=True, exist_ok=True)
    (campaign / "campaign.toml").write_text(f'[campaign]\nname = "{name}"\nreplicas = {len(runs)}\nseed = 2014\n')
    manifest_runs = []
    for i, run in enumerate(runs):
        params = run.get("parameters", {})
        run_id = hashlib.sha256(json.dumps([i, params], sort_keys=True).encode()).hexdigest()[:10]
        seed = 1000 + i
        manifest_runs.append({"id": run_id, "replica": i, "seed": seed, "parameters": params})
        run_dir = campaign / "runs" / run_id
        run_dir.mkdir(exist_ok=True)
        (run_dir / "config.json").write_text(json.dumps({"seed": seed}))
        state = run.get("state", "done")
        if state is not None:
            status = {"state": state, "attempts": 1, "error": run.get("error"), "wall_time": 3600.0,
                      "simulated_time": 1.0, "markers": 1200, "steps": 100, "device": run.get("device", "cuda:0"),
                      "device_name": "NVIDIA H100 80GB HBM3", "host": "gpu-host",
                      "versions": {"pinch": "0.1.0", "warp": "1.19.0"}, "git_commit": "abc1234",
                      "updated": "2026-12-13T15:00:00+00:00"}
            (run_dir / "status.json").write_text(json.dumps(status))
        if run.get("dataset") is not None:
            run["dataset"].to_netcdf(run_dir / "result.nc", engine="netcdf4")
        if run.get("diverged") is not None:
            run["diverged"].to_netcdf(run_dir / "diverged.nc", engine="netcdf4")
    manifest = {"campaign": name, "description": "synthetic test campaign", "scale": "ci", "seed": 2014,
                "parameters": list(parameters), "analysis": analysis or {}, "runs": manifest_runs}
    (campaign / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return campaign


def uniform_disc(rng, n, reach=1.0):
    """n radial positions r/R uniform over the disc r/R <= reach."""
    return reach * np.sqrt(rng.uniform(0, 1, n))
