"""Samples of a run's observables, gathered into an xarray.Dataset with CF-style attributes."""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .config import BoxDomain, ChannelDomain, DuctDomain, PipeDomain, SimulationConfig
from .geometry import FLUID, velocity_at


def profile_axis(config: SimulationConfig) -> tuple[str, float, str]:
    """(name, extent, long name) of the coordinate the velocity profile is binned along."""
    d = config.domain
    if isinstance(d, PipeDomain):
        return "r", d.radius, "distance from the pipe axis"
    if isinstance(d, (ChannelDomain, DuctDomain)):
        return "y", d.width, "wall-normal coordinate y"
    if isinstance(d, BoxDomain):
        return "y", d.size[1], "coordinate y"
    raise TypeError(f"unknown domain {d!r}")


def profile_coordinate(config: SimulationConfig, positions: np.ndarray) -> np.ndarray:
    """Each position's coordinate along the profile axis [m]."""
    if isinstance(config.domain, PipeDomain):
        return np.hypot(positions[:, 1], positions[:, 2])
    return positions[:, 1]


def lateral_variable(config: SimulationConfig) -> str:
    """Name of the variable holding the bodies' normalised lateral position."""
    if isinstance(config.domain, PipeDomain):
        return "body_radial_position"
    if isinstance(config.domain, (ChannelDomain, DuctDomain)):
        return "body_wall_distance"
    return "body_position"


#: Long names of the lateral variables, and their short labels.
LATERAL_LONG_NAMES = {
    "body_radial_position": "r/R, distance of the centre from the axis over the pipe radius",
    "body_wall_distance": "y/w, distance of the centre from the wall y = 0 over the gap",
}
LATERAL_LABELS = {"body_radial_position": "r/R", "body_wall_distance": "y/w"}


def lateral_position(config: SimulationConfig, positions: np.ndarray) -> np.ndarray | None:
    """r/R (pipe) or y/w (channel, duct) of body centres ``positions`` [m] (shape (..., 3)); None in a box."""
    d = config.domain
    if isinstance(d, PipeDomain):
        return np.hypot(positions[..., 1], positions[..., 2]) / d.radius
    if isinstance(d, (ChannelDomain, DuctDomain)):
        return positions[..., 1] / d.width
    return None


def mean_pressure(config: SimulationConfig, mass: np.ndarray, rho: np.ndarray) -> float:
    """The fluid's pressure of Eq. 7 (with the background pressure) averaged over its volume
    sum m / rho [Pa]: in a closed box only its variations act in the continuum, but its mean acts
    on bodies through the discretisation's error (FluidConfig.conserve_volume)."""
    f = config.fluid
    rho = rho.astype(np.float64)
    pressure = config.sound_speed**2 * f.density / f.eos_exponent * ((rho / f.density) ** f.eos_exponent - 1.0)
    volume = mass / rho
    return float(np.sum(volume * pressure) / np.sum(volume) + f.background_pressure)


#: Nearest-neighbour distance below which a fluid marker counts as paired [marker spacings dx]:
#: on the initial lattice every marker's nearest neighbour is 1 dx away.
PAIRED_SPACING = 0.5


def pairing(nearest_spacing: np.ndarray) -> tuple[float, float]:
    """The fraction of fluid markers nearer than PAIRED_SPACING to another [1], and the smallest
    such distance [dx], from each fluid marker's nearest fluid-neighbour distance [dx]
    (solver.kernels.spacing); NaN for no markers."""
    if nearest_spacing.size == 0:
        return math.nan, math.nan
    return float(np.mean(nearest_spacing < PAIRED_SPACING)), float(np.min(nearest_spacing))


class Recorder:
    """Accumulates samples of the fluid and builds the run's dataset.

    Each sample: time, step, time step, kinetic energy, max |rho/rho0 - 1|, the fluid's mean
    pressure (Eq. 7 from its density, volume-weighted), the fraction of fluid markers paired and
    the nearest fluid pair's distance (``pairing``; state["nearest_spacing"] [m]), the bulk velocity and
    driving acceleration (solver.driving) and the mean x-velocity of the fluid in bins across the
    channel or pipe, with the analytical laminar profile at the bin centres where one exists
    (start-up from rest, or the steady profile for a steady start).
    """

    def __init__(self, config: SimulationConfig):
        self.config = config
        _, extent, _ = profile_axis(config)
        bins = config.profile_bins or max(1, round(extent / config.spacing))
        self.edges = np.linspace(0.0, extent, bins + 1)
        self.centres = 0.5 * (self.edges[1:] + self.edges[:-1])
        self.rows: list[dict] = []

    def sample(self, *, time: float, step: int, time_step: float, state: dict[str, np.ndarray],
               bulk_velocity: float, drive_acceleration: float, bodies: dict[str, np.ndarray] | None = None) -> None:
        fluid = state["kind"] == FLUID
        v, m, rho = state["v"][fluid], state["mass"][fluid], state["rho"][fluid]
        coord = profile_coordinate(self.config, state["x"][fluid])
        which = np.digitize(coord, self.edges) - 1
        inside = (which >= 0) & (which < len(self.centres))
        counts = np.bincount(which[inside], minlength=len(self.centres))
        sums = np.bincount(which[inside], weights=v[inside, 0], minlength=len(self.centres))
        with np.errstate(invalid="ignore", divide="ignore"):
            profile = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
        paired, nearest = pairing(state["nearest_spacing"][fluid] / self.config.spacing)
        self.rows.append(dict(
            time=time, step=step, time_step=time_step,
            kinetic_energy=float(0.5 * np.sum(m * np.sum(v.astype(np.float64) ** 2, axis=1))),
            max_density_deviation=float(np.max(np.abs(rho / self.config.fluid.density - 1.0))),
            mean_pressure=mean_pressure(self.config, m, rho),
            paired_fraction=paired, nearest_fluid_spacing=nearest,
            bulk_velocity=float(bulk_velocity), drive_acceleration=float(drive_acceleration),
            velocity_profile=profile,
            bodies=bodies,
        ))

    #: Scalar series of a sample, as ``to_arrays`` stores them.
    SERIES = ("time", "step", "time_step", "kinetic_energy", "max_density_deviation")
    #: Series that checkpoints written before them lack (NaN for those samples).
    LATER_SERIES = ("bulk_velocity", "drive_acceleration", "mean_pressure", "paired_fraction", "nearest_fluid_spacing")

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The samples so far as arrays with the sample along axis 0 ("bodies.KEY" for body data), for a checkpoint."""
        out = {key: np.array([r[key] for r in self.rows]) for key in self.SERIES + self.LATER_SERIES}
        out["velocity_profile"] = np.array([r["velocity_profile"] for r in self.rows]).reshape(-1, len(self.centres))
        if self.rows and self.rows[0]["bodies"] is not None:
            for key in self.rows[0]["bodies"]:
                out[f"bodies.{key}"] = np.stack([r["bodies"][key] for r in self.rows])
        return out

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        """Replaces the samples by those of ``to_arrays``."""
        body_keys = [k for k in arrays if k.startswith("bodies.")]
        self.rows = []
        for k in range(len(arrays["time"])):
            row = {key: arrays[key][k].item() for key in self.SERIES}
            row.update({key: arrays[key][k].item() if key in arrays else np.nan for key in self.LATER_SERIES})
            row["velocity_profile"] = arrays["velocity_profile"][k]
            row["bodies"] = {key[len("bodies."):]: arrays[key][k] for key in body_keys} if body_keys else None
            self.rows.append(row)

    def _analytic_profile(self, times: np.ndarray) -> np.ndarray | None:
        centres = np.zeros((len(self.centres), 3))
        if isinstance(self.config.domain, DuctDomain):
            centres[:, 2] = self.config.domain.width / 2
        centres[:, 1] = self.centres
        steady_start = self.config.initial_velocity == "steady"
        rows = [velocity_at(self.config, centres, np.inf if steady_start else t) for t in times]
        if any(r is None for r in rows):
            return None
        return np.stack(rows)

    def dataset(self, attrs: dict) -> xr.Dataset:
        """The samples so far, with ``attrs`` added to the dataset's attributes."""
        times = np.array([r["time"] for r in self.rows])
        name, _, long_name = profile_axis(self.config)
        coords = {
            "time": ("time", times, {"units": "s", "long_name": "simulated time"}),
            "profile_bin": ("profile_bin", np.arange(len(self.centres)), {"units": "1", "long_name": "index of the velocity-profile bin"}),
            "profile_coordinate": ("profile_bin", self.centres,
                                   {"units": "m", "long_name": f"{long_name} at the bin centre", "axis_name": name}),
        }

        def series(key, units, long_name):
            return ("time", np.array([r[key] for r in self.rows]), {"units": units, "long_name": long_name})

        data = {
            "step": series("step", "1", "time steps taken"),
            "time_step": series("time_step", "s", "time step in use"),
            "kinetic_energy": series("kinetic_energy", "J", "kinetic energy of the fluid"),
            "max_density_deviation": series("max_density_deviation", "1", "max |rho/rho0 - 1| over fluid markers"),
            "mean_pressure": series("mean_pressure", "Pa", "mean pressure of the fluid, Eq. 7 from each marker's "
                                                           "density, weighted by its volume m / rho"),
            "paired_fraction": series("paired_fraction", "1", "fraction of fluid markers whose nearest fluid "
                                                              f"neighbour is nearer than {PAIRED_SPACING} dx (the "
                                                              "pairing instability; 0 on the initial lattice)"),
            "nearest_fluid_spacing": series("nearest_fluid_spacing", "1", "distance of the nearest two fluid "
                                                                          "markers, in marker spacings dx"),
            "bulk_velocity": series("bulk_velocity", "m s-1", "mean x-velocity of fluid and bodies, weighted by "
                                                              "the fluid's mass and the fluid mass each body displaces "
                                                              "(the flow rate over the cross-section)"),
            "drive_acceleration": series("drive_acceleration", "m s-2", "x-component of the driving body "
                                                                        "acceleration f of Eq. 5 in use"),
            "velocity_profile": (("time", "profile_bin"), np.stack([r["velocity_profile"] for r in self.rows]),
                                 {"units": "m s-1", "long_name": f"mean x-velocity of the fluid in bins of {name}"}),
        }
        if self.config.bodies:
            data.update(self._body_variables())
            coords["body"] = ("body", np.arange(len(self.config.bodies)), {"units": "1", "long_name": "body index"})
            coords["component"] = ("component", ["x", "y", "z"])
            coords["quaternion_component"] = ("quaternion_component", ["x", "y", "z", "w"])
        analytic = self._analytic_profile(times)
        if analytic is not None:
            data["analytic_velocity_profile"] = (
                ("time", "profile_bin"), analytic,
                {"units": "m s-1", "long_name": "analytical laminar x-velocity at the bin centre"},
            )
        if self.config.bodies:
            attrs = {**attrs, "lateral_variable": lateral_variable(self.config)}
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def _body_variables(self) -> dict:
        """Per-body trajectories and loads (docs/data-format.md, "Body variables")."""
        def stack(key):
            return np.stack([r["bodies"][key] for r in self.rows])

        vec, quat = ("time", "body", "component"), ("time", "body", "quaternion_component")
        position = stack("position")
        data = {
            "body_position": (vec, position, {"units": "m", "long_name": "body centre (x unwrapped across the periodic boundary)"}),
            "body_travel": (("time", "body"), stack("travel"), {"units": "m", "long_name": "axial distance travelled since t = 0"}),
            "body_quaternion": (quat, stack("quaternion"), {"units": "1", "long_name": "orientation, Euler parameters (x, y, z, w)"}),
            "body_velocity": (vec, stack("velocity"), {"units": "m s-1", "long_name": "body velocity"}),
            "body_angular_velocity": (vec, stack("angular_velocity"), {"units": "rad s-1", "long_name": "angular velocity, world frame"}),
            "body_force": (vec, stack("force"), {"units": "N", "long_name": "force of the fluid on the body (pair forces, lubrication, driving pressure gradient)"}),
            "body_torque": (vec, stack("torque"), {"units": "N m", "long_name": "torque of the fluid about the body centre"}),
            "body_mean_force": (vec, stack("mean_force"), {
                "units": "N", "long_name": "body_force averaged over the sample interval ending here (impulse over "
                                           "time; at t = 0 the first loads)"}),
            "body_mean_torque": (vec, stack("mean_torque"), {
                "units": "N m", "long_name": "body_torque averaged over the sample interval ending here"}),
            "body_radii": (("body", "component"), np.array([b.radii for b in self.config.bodies]), {"units": "m", "long_name": "semi-axes of the body"}),
            "body_shape": (("body",), np.array([b.shape for b in self.config.bodies]), {"long_name": "body shape"}),
            "body_motion": (("body",), np.array([b.motion for b in self.config.bodies]),
                            {"long_name": "motion mode (solver.BodyConfig.motion)"}),
        }
        lateral = lateral_position(self.config, position)
        if lateral is not None:
            name = lateral_variable(self.config)
            data[name] = (("time", "body"), lateral, {"units": "1", "long_name": LATERAL_LONG_NAMES[name]})
        return data
