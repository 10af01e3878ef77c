"""How each body moves against the flow it was put in: its slip along the flow and its spin.

A check of the fluid-body coupling that every pipe or channel run with bodies can be put to, migrating or not.
The undisturbed flow at a body is the run's laminar solution (``analytic_velocity_profile``, in bins of r or y:
the steady profile, or the start-up from rest, with any wall velocities) scaled to the flow rate the run measured
(``bulk_velocity`` over the profile's cross-section mean; unscaled where the run did not sample it), at the body
centre's r or y: a quadratic through the three bins nearest to it gives u, du/dn and d2u/dn2 there, exactly for a
steady profile. The measured profile would not do: near a body its mean holds the body's own disturbance (at
a = 5 dx in a pipe, the shear at the sphere's radius 2% below the laminar one; for a cylinder spanning its channel,
far more). Per body and sample:

- ``slip_ratio`` (``relative_motion``): the body's x-velocity over u at its centre (1: it moves with the fluid there);
- ``spin_ratio``: the component of its angular velocity along half the local vorticity, over half the vorticity
  (1: it turns with the fluid, as a free sphere or cylinder does in Stokes flow; 0: it does not turn). With
  u = u(r) e_x in a pipe (axis y = z = 0) the vorticity is u'(r) (0, z, -y) / r; with u = u(y) e_x in a channel,
  -u'(y) e_z;
- ``shear_reynolds_number``: Re_s = s a^2 rho / mu with s = |du/dn| the local shear rate and a the body size;
- for spheres, what theory expects of a free neutrally buoyant sphere: ``faxen_slip_ratio``, Faxen's law
  U = u + (a^2/6) lap u over u (Stokes flow; Happel & Brenner 1965), lap u = u'' + u'/r in a pipe, u'' in a
  channel; and ``inertial_spin_ratio``, the spin of a sphere in an unbounded simple shear at small Re_s,
  omega / (s/2) = 1 - 0.108 Re_s^(3/2) (Meibohm et al. 2016, Phys. Rev. Fluids 1, 084203: omega/s =
  1/2 - 0.0540 Re_s^(3/2), confirmed there by simulations). Neither holds walls or the curvature of the profile,
  so they are yardsticks, not targets. Other shapes get NaN.

``motion_summary`` averages these over the last ``window`` fraction of each run's samples, as
``analysis.equilibrium`` does for the position.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from . import dimensionless
from .equilibrium import late_window

#: Half vorticities smaller than this fraction of the profile's largest (at the wall) leave the spin ratio
#: undefined (NaN): on the pipe axis or the channel's centreline the fluid does not turn.
MIN_VORTICITY_FRACTION = 0.02

#: Meibohm et al. (2016): omega / (s/2) = 1 - SPIN_INERTIA_COEFFICIENT Re_s^(3/2) for a sphere in simple shear.
SPIN_INERTIA_COEFFICIENT = 0.108


def profile_at(coordinate: np.ndarray, profile: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u, du/dn and d2u/dn2 of a binned profile at lateral coordinates ``at``, from the quadratic through the three
    bins nearest to each (one-sided at the ends); exact for a parabola.

    coordinate: bin centres, increasing (NaN bins are padding and skipped) [m]; profile: (samples, bins) [m/s];
    at: (samples, points) [m]. NaN where a sample's profile is missing or fewer than three bins are given.
    """
    valid = np.isfinite(coordinate)
    c, values = coordinate[valid], profile[:, valid]
    if len(c) < 3:
        nan = np.full(at.shape, np.nan)
        return nan, nan, nan
    finite_at = np.where(np.isfinite(at), at, c[0])
    upper = np.clip(np.searchsorted(c, finite_at), 1, len(c) - 1)
    nearest = np.where(finite_at - c[upper - 1] < c[upper] - finite_at, upper - 1, upper)
    first = np.clip(nearest - 1, 0, len(c) - 3)
    nodes = [c[first + i] for i in range(3)]
    node_values = [np.take_along_axis(values, first + i, axis=1) for i in range(3)]
    u = du = d2u = 0.0
    for i in range(3):
        others = [nodes[j] for j in range(3) if j != i]
        denominator = (nodes[i] - others[0]) * (nodes[i] - others[1])
        u = u + node_values[i] * (finite_at - others[0]) * (finite_at - others[1]) / denominator
        du = du + node_values[i] * ((finite_at - others[0]) + (finite_at - others[1])) / denominator
        d2u = d2u + node_values[i] * 2.0 / denominator
    missing = ~np.isfinite(at)
    return tuple(np.where(missing, np.nan, x) for x in (u, du, d2u))


def _with_runs(ds: xr.Dataset) -> xr.Dataset:
    """A run's dataset as a collection of one run (the dims a collection has), a collection as it is."""
    if "run" in ds.dims:
        return ds
    ds = ds.reset_coords([c for c in ("profile_coordinate",) if c in ds.coords])
    return ds.expand_dims(run=[0])


def _section_mean(coordinate: np.ndarray, profile: np.ndarray, pipe: bool) -> np.ndarray:
    """The cross-section mean of binned profiles (samples, bins): bins weighted by r in a pipe, equally in a channel."""
    valid = np.isfinite(coordinate)
    weight = coordinate[valid] if pipe else np.ones(int(valid.sum()))
    return profile[:, valid] @ weight / weight.sum()


def undisturbed_flow(ds: xr.Dataset) -> xr.Dataset:
    """The undisturbed flow at each body's centre, dims (run, time, body) (a single run gets a run dimension of
    one): ``velocity`` u [m/s], ``half_vorticity`` (with a component dim) [1/s], ``shear_rate`` |du/dn| [1/s],
    ``laplacian`` lap u [1/(m s)] and ``wall_half_vorticity``, half the largest |du/dn| of the profile [1/s].

    Pipe and channel runs with an ``analytic_velocity_profile`` only: ValueError otherwise.
    """
    kind = dimensionless.domain_kind(ds)
    if kind not in ("pipe", "channel"):
        raise ValueError(f"the undisturbed flow at a body of a {kind!r} domain is not a profile of r or y alone "
                         "(pipe and channel only)")
    if "analytic_velocity_profile" not in ds.variables:
        raise ValueError("the dataset has no analytic_velocity_profile, the laminar flow the bodies are compared with")
    ds = _with_runs(ds)
    position = ds["body_position"].transpose("run", "time", "body", "component").values
    y, z = position[..., 1], position[..., 2]
    lateral = np.hypot(y, z) if kind == "pipe" else y
    coordinate = ds["profile_coordinate"]
    coordinate = np.broadcast_to(coordinate.values, (ds.sizes["run"], ds.sizes["profile_bin"])) \
        if "run" not in coordinate.dims else coordinate.transpose("run", "profile_bin").values
    profile = ds["analytic_velocity_profile"].transpose("run", "time", "profile_bin").values.copy()
    bulk = ds["bulk_velocity"].transpose("run", "time").values if "bulk_velocity" in ds.variables else None
    u, du, d2u, wall = (np.full(lateral.shape, np.nan) for _ in range(4))
    for r in range(ds.sizes["run"]):
        valid = np.isfinite(coordinate[r])
        if valid.sum() < 3:
            continue
        if bulk is not None:
            mean = _section_mean(coordinate[r], profile[r], kind == "pipe")
            with np.errstate(invalid="ignore", divide="ignore"):
                scale = np.where(np.isfinite(bulk[r]) & (mean != 0), bulk[r] / mean, 1.0)
            profile[r] *= scale[:, None]
        u[r], du[r], d2u[r] = profile_at(coordinate[r], profile[r], lateral[r])
        gradient = np.gradient(profile[r][:, valid], coordinate[r][valid], axis=1)
        with np.errstate(invalid="ignore"):
            wall[r] = 0.5 * np.nanmax(np.abs(gradient), axis=1, initial=0.0)[:, None]
    half = np.zeros(position.shape)
    if kind == "pipe":
        with np.errstate(invalid="ignore", divide="ignore"):
            half[..., 1], half[..., 2] = 0.5 * du * z / lateral, -0.5 * du * y / lateral
            laplacian = d2u + np.where(lateral > 0, du / lateral, d2u)
    else:
        half[..., 2] = -0.5 * du
        laplacian = d2u
    dims = ("run", "time", "body")
    coords = {name: ds[name] for name in dims if name in ds.coords}
    return xr.Dataset({"velocity": (dims, u), "half_vorticity": (dims + ("component",), half),
                       "shear_rate": (dims, np.abs(du)), "laplacian": (dims, laplacian),
                       "wall_half_vorticity": (dims, wall)}, coords=coords | {"component": ["x", "y", "z"]})


def _spheres(ds: xr.Dataset) -> xr.DataArray:
    """True for the bodies that are spheres."""
    return ds["body_shape"] == "sphere" if "body_shape" in ds.variables else xr.DataArray(False)


def relative_motion(ds: xr.Dataset) -> xr.Dataset:
    """Per body and sample, dims (run, time, body), from one evaluation of ``undisturbed_flow``:

    - ``slip_ratio``: the body's x-velocity over u at its centre (NaN where u = 0);
    - ``spin_ratio``: omega . w / |w|^2 with w half the undisturbed vorticity there (NaN where |w| is below
      MIN_VORTICITY_FRACTION of the wall's);
    - ``shear_reynolds_number``: Re_s = s a^2 rho / mu (s the undisturbed shear rate, a the body size);
    - ``faxen_slip_ratio``: a free sphere's slip by Faxen's law, 1 + a^2 lap u / (6 u) (NaN for other shapes).
    """
    many = _with_runs(ds)
    flow = undisturbed_flow(many)
    u, w = flow["velocity"], flow["half_vorticity"]
    w2 = (w**2).sum("component")
    turning = (np.sqrt(w2) >= MIN_VORTICITY_FRACTION * flow["wall_half_vorticity"]) & (w2 > 0)
    size = dimensionless.body_size(many)
    rho, mu = dimensionless.physical(many, "density"), dimensionless.physical(many, "viscosity")
    moving = u.where(u != 0)
    ratios = xr.Dataset({
        "slip_ratio": (many["body_velocity"].sel(component="x", drop=True) / moving).assign_attrs(
            long_name="body x-velocity over the undisturbed flow's at its centre", units="1"),
        "spin_ratio": ((many["body_angular_velocity"] * w).sum("component") / w2.where(turning)).assign_attrs(
            long_name="angular velocity over half the undisturbed vorticity at the centre", units="1"),
        "shear_reynolds_number": (flow["shear_rate"] * size**2 * rho / mu).assign_attrs(
            long_name="shear Reynolds number", units="1"),
        "faxen_slip_ratio": (1 + size**2 * flow["laplacian"] / (6 * moving)).where(_spheres(many)).assign_attrs(
            long_name="Faxen's slip ratio of a sphere", units="1"),
    })
    return ratios.transpose("run", "time", "body")


def inertial_spin_ratio(reynolds):
    """omega / (s/2) = 1 - 0.108 Re_s^(3/2) of a free sphere in an unbounded simple shear (Meibohm et al. 2016);
    ``reynolds``: Re_s, a number, a numpy array or a DataArray."""
    return 1 - SPIN_INERTIA_COEFFICIENT * reynolds**1.5


def motion_summary(ds: xr.Dataset, *, window: float = 0.25) -> xr.Dataset:
    """Per run and body, the means over the last ``window`` fraction of the run's sampled span of the lateral
    position, ``slip_ratio``, ``spin_ratio``, ``shear_reynolds_number`` and, for spheres, ``faxen_slip_ratio`` and
    ``inertial_spin_ratio`` (of the mean Re_s); ``motion`` where the runs record it. Dims (run, body)."""
    many = _with_runs(ds)
    lateral = dimensionless.lateral_position(many)
    late = late_window(many, lateral, window)
    means = relative_motion(many).where(late).mean("time")
    summary = xr.Dataset({"lateral_position": lateral.where(late).mean("time")}).merge(means)
    summary["inertial_spin_ratio"] = inertial_spin_ratio(means["shear_reynolds_number"]).where(_spheres(many))
    if "body_motion" in many.variables:
        summary["motion"] = many["body_motion"]
    return summary.transpose("run", "body").assign_attrs(window=window, lateral_label=dimensionless.lateral_label(ds))
