"""Dimensionless groups of a run or a collection, computed in one place from dataset attributes.

Every physical number comes from the dataset (docs/data-format.md): a run's attributes, or in a
collection (``analysis.collect``) the per-run coordinates of the same names. Nothing here needs
``solver``.

Definitions (SI inputs):

- lateral scale ``R`` of a pipe (its radius) or ``w`` of a channel or duct (wall gap or side);
  the lateral position is r/R (pipe) or y/w (channel, duct);
- body size ``a``: the volume-equivalent radius (a1 a2 a3)^(1/3) of the body's semi-axes, which is
  the radius of a sphere or a cylinder;
- dimensionless distance from the inlet (paper §3.4): L = (a/R)(a v rho/mu)(l/R) with
  v = (a/R)^2 V, i.e. L = (a/R)^3 (rho V a / mu)(l/R), l the body's unwrapped axial travel, V the
  mean velocity. Channels use the same formula with R replaced by w (no counterpart in the paper);
- dimensionless time t* = t V / D_Re, with D_Re the length of the Reynolds number: D = 2R for a pipe
  (Re = rho V D / mu), w for a channel or duct (Re = rho V w / mu). For channels this is the paper's
  t* = t V / w (§3.2, §4.6); for pipes the paper gives no definition and we use the diameter, the
  length its Re uses, so that t* counts pipe diameters travelled by the mean flow;
- lift coefficient (``lift_coefficient``) of a lateral force F_L [N] on a body:
  c_L = F_L R^2 / (rho V^2 a^4) for a sphere or an ellipsoid, and for a cylinder (a channel's 2D
  body spanning its periodic depth l) the force per unit length over the same scale,
  c_L = F_L w^2 / (rho V^2 a^3 l). This is the scaling F_L = f_L rho U^2 a^4 / D^2 of Asmolov 1999
  (J. Fluid Mech. 381, 63) and Di Carlo et al. 2009 (Phys. Rev. Lett. 102, 094503), written with
  our V (mean velocity, not the maximum), R (pipe radius or channel width, not the hydraulic
  diameter) and a (radius, not diameter): in a pipe Di Carlo's f_L = c_L / 16, and the lift of
  Matas et al. 2004 (F_r = lift rho U_max^2 a^4 / (8 sqrt(2) R^2)) is 2 sqrt(2) c_L.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

LATERAL_LABELS = {"pipe": "r/R", "channel": "y/w", "duct": "y/w"}


def physical(ds: xr.Dataset, name: str) -> xr.DataArray:
    """A physical parameter: the variable ``name`` of a collection, else the run attribute ``name``."""
    if name in ds.variables:
        return ds[name]
    if name in ds.attrs:
        return xr.DataArray(float(ds.attrs[name]))
    raise KeyError(f"the dataset has neither a variable nor an attribute {name!r} (docs/data-format.md lists "
                   "the attributes every run carries)")


def domain_kind(ds: xr.Dataset) -> str:
    """'pipe', 'channel', 'duct' or 'box' (attribute ``domain_kind``)."""
    if "domain_kind" not in ds.attrs:
        raise KeyError("the dataset has no 'domain_kind' attribute (docs/data-format.md)")
    return str(ds.attrs["domain_kind"])


def lateral_label(ds: xr.Dataset) -> str:
    """'r/R' for a pipe, 'y/w' for a channel or duct."""
    kind = domain_kind(ds)
    if kind not in LATERAL_LABELS:
        raise ValueError(f"a {kind!r} domain has no walls, hence no lateral position")
    return LATERAL_LABELS[kind]


def lateral_scale(ds: xr.Dataset) -> xr.DataArray:
    """R of a pipe or w of a channel or duct [m]."""
    kind = domain_kind(ds)
    if kind == "pipe":
        return physical(ds, "radius")
    if kind in ("channel", "duct"):
        return physical(ds, "width")
    raise ValueError(f"a {kind!r} domain has no lateral scale (only pipe, channel and duct do)")


def reynolds_length(ds: xr.Dataset) -> xr.DataArray:
    """The length in the Reynolds number: 2R for a pipe, w for a channel or duct [m]."""
    return 2 * lateral_scale(ds) if domain_kind(ds) == "pipe" else lateral_scale(ds)


def body_size(ds: xr.Dataset) -> xr.DataArray:
    """Each body's volume-equivalent radius a = (a1 a2 a3)^(1/3) [m], NaN for padding."""
    radii = ds["body_radii"]
    return np.exp(np.log(radii).mean("component"))


def size_ratio(ds: xr.Dataset) -> xr.DataArray:
    """a/R (pipe) or a/w (channel) of each body."""
    return body_size(ds) / lateral_scale(ds)


def _distance_per_travel(ds: xr.Dataset) -> xr.DataArray:
    """dL/dl = (a/R)^3 (rho V a / mu) / R [1/m], per body."""
    a, scale = body_size(ds), lateral_scale(ds)
    rho, mu, v = physical(ds, "density"), physical(ds, "viscosity"), physical(ds, "mean_velocity")
    return (a / scale) ** 3 * (rho * v * a / mu) / scale


def dimensionless_distance(ds: xr.Dataset, travel) -> xr.DataArray:
    """L = (a/R)(a v rho/mu)(l/R), v = (a/R)^2 V (paper §3.4) of an axial travel ``travel`` [m]."""
    return _distance_per_travel(ds) * travel


def travel_at_distance(ds: xr.Dataset, distance: float) -> xr.DataArray:
    """The axial travel l [m] at which each body reaches the dimensionless distance L (paper §3.4)."""
    return distance / _distance_per_travel(ds)


def dimensionless_time(ds: xr.Dataset) -> xr.DataArray:
    """t* = t V / D_Re (D = 2R for a pipe, w for a channel or duct), per sample (and run)."""
    return ds["time"] * physical(ds, "mean_velocity") / reynolds_length(ds)


def dimensionless_travel(ds: xr.Dataset) -> xr.DataArray:
    """Each body's axial travel over the lateral scale, x/R (pipe, paper Fig. 11) or x/w (channel)."""
    return ds["body_travel"] / lateral_scale(ds)


def lateral_position(ds: xr.Dataset) -> xr.DataArray:
    """r/R or y/w of each body, the variable the attribute ``lateral_variable`` names."""
    name = ds.attrs.get("lateral_variable")
    if name not in ("body_radial_position", "body_wall_distance"):
        raise KeyError(f"attribute lateral_variable is {name!r}; it must be 'body_radial_position' or "
                       "'body_wall_distance' in a dataset with bodies (docs/data-format.md)")
    if name not in ds.variables:
        raise KeyError(f"attribute lateral_variable names {name!r} but the dataset has no such variable")
    return ds[name]


def lift_coefficient(ds: xr.Dataset, force) -> xr.DataArray:
    """c_L of a lateral force ``force`` [N] on each body: F_L R^2 / (rho V^2 a^4), a cylinder's per unit length.

    Definitions and sources in the module docstring. A cylinder needs the channel's periodic depth
    (attribute ``depth``); a run with cylinders that lacks it is an error.
    """
    a, scale = body_size(ds), lateral_scale(ds)
    dynamic_pressure = physical(ds, "density") * physical(ds, "mean_velocity") ** 2
    coefficient = force * scale**2 / (dynamic_pressure * a**4)
    if "body_shape" not in ds.variables or not bool((ds["body_shape"] == "cylinder").any()):
        return coefficient
    cylinder = ds["body_shape"] == "cylinder"
    depth = physical(ds, "depth") if "depth" in ds.variables or "depth" in ds.attrs else xr.DataArray(np.nan)
    lacking = cylinder.any("body") & depth.isnull()
    if bool(lacking.any()):
        ids = np.ravel(ds["run_id"].where(lacking, drop=True).values) if "run_id" in ds.coords else []
        runs = [str(i) for i in ids if str(i)]
        where = "runs " + ", ".join(runs) if runs else "this run"
        raise ValueError(f"cylinders in {where}: their lift per unit length needs the channel's periodic depth along z "
                         "(the cylinder's length, the SimulationConfig's domain.depth), which the attribute depth "
                         "gives in result.nc files as pinch's solver writes them")
    return xr.where(cylinder, force * scale**2 / (dynamic_pressure * a**3 * depth), coefficient)
