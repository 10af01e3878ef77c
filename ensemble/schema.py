"""Campaign files: TOML read into typed, validated models (docs/campaigns.md is the schema).

``load_campaign(path, scale)`` reads the file, applies the ``[scale.NAME]`` overrides (over those of
the scale it ``extends``, if it names one), validates every table and every sweep point, and
returns a ``Campaign``. Any error raises ``CampaignError`` naming the file, the key path (where the
value was written: a scale table or a sweep entry) and the rule; nothing is run from a file that
does not load.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from solver.config import BODY_MOTIONS as MOTIONS
from solver.config import INTEGRATORS, KERNELS
from solver.shapes import SHAPES

from .tables import (
    MISSING, CampaignError, Table, boolean, choice, fraction, is_number, list_of, non_negative, number, positive, text, vector, whole,
)

SECTIONS = ("campaign", "base", "sweep", "placement", "scale", "analysis")
SCALABLE = ("campaign", "base", "sweep", "placement", "analysis")
EXTENDS = "extends"  #: the key of a scale table naming the scale it builds on
DOMAINS = ("pipe", "channel", "duct")
BODY_STARTS = ("with_fluid", "at_rest")
FIGURES = ("trajectories", "distributions", "stable_position", "velocity_profile", "lift_profile")
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")

#: [base] keys passed to SimulationConfig as they are, with their checks.
BASE_OPTIONS: dict[str, Callable] = {
    "smoothing_ratio": number, "initial_velocity": text, "profile_bins": whole(1),
    "jitter": number, "lubrication_cutoff": positive, "hold_flow_rate": boolean,
}


@dataclass(frozen=True)
class BodySpec:
    """[base.body]: the shape and material of the campaign's bodies.

    radii: semi-axes [m], or radii_ratio: semi-axes over the pipe radius R (channel, duct: the
    width w); motion: one of solver.config.BODY_MOTIONS; density [kg/m^3] or density_ratio (over
    the fluid's); neither: neutrally buoyant; start: one of BODY_STARTS, "with_fluid" (the initial
    flow's velocity and half its vorticity at the centre) or "at_rest" (released from rest into it).
    """

    shape: str
    radii: tuple[float, float, float] | None
    radii_ratio: tuple[float, float, float] | None
    motion: str
    density: float | None
    density_ratio: float | None
    start: str = "with_fluid"


@dataclass(frozen=True)
class BaseSpec:
    """[base]: one run's physics, in physical or dimensionless terms (resolved by ensemble.resolve).

    Choices of alternative keys are kept as (key, value), so that errors found later name the key.
    size: pipe radius R or channel/duct width w [m]; resolution: ("spacing", dx [m]) |
    ("markers_across", n) | ("markers_per_body_radius", n); length, depth: ("length", [m]) |
    ("length_in_body_radii", n) or None for the shortest periodic extent; flow: ("reynolds", Re) |
    ("body_force", (fx, fy, fz) [m/s^2]) | None; end_time, sample_interval: ("end_time", [s]) |
    ("end_time_star", t*); fluid, time, health, options: keyword arguments passed through.
    """

    domain: str
    size: float
    resolution: tuple[str, float]
    length: tuple[str, float] | None
    depth: tuple[str, float] | None
    flow: tuple[str, Any] | None
    wall_velocities: tuple[float, float]
    end_time: tuple[str, float]
    sample_interval: tuple[str, float]
    fluid: dict[str, float]
    time: dict[str, Any]
    health: dict[str, float]
    options: dict[str, Any]
    body: BodySpec | None


@dataclass(frozen=True)
class PlacementSpec:
    """[placement]: how many bodies each replica holds and where they start.

    count: ("bodies", n) | ("bodies", (lo, hi)) drawn per replica | ("volume_fraction", phi);
    gap: ("gap", [m]) | ("gap_in_spacings", n), the least surface distance from walls and other
    bodies; lateral_position: a fixed initial r/R (pipe) or y/w (channel), else uniform.
    """

    count: tuple[str, Any]
    gap: tuple[str, float]
    lateral_position: float | None


@dataclass(frozen=True)
class Point:
    """One point of the sweep: its swept values and the validated [base] and [placement] there.

    locate maps a dotted key to where it was written (for errors found while resolving runs).
    """

    parameters: dict[str, Any]
    base: BaseSpec
    placement: PlacementSpec | None
    locate: Callable[[str], str]


@dataclass(frozen=True)
class Campaign:
    """A loaded campaign file: ``text`` is the file as read, ``scale`` the applied scale (or None)."""

    file: str
    text: str
    scale: str | None
    name: str
    description: str
    replicas: int
    seed: int
    parameters: tuple[str, ...]
    points: tuple[Point, ...]
    analysis: dict[str, Any]
    scales: tuple[str, ...]

    def error(self, point: Point, key: str, rule: str, value: Any = MISSING) -> CampaignError:
        """A CampaignError for ``key`` of ``point``, shown where the key was written."""
        return CampaignError(self.file, point.locate(key), rule, value)


# ------------------------------------------------------------------ loading
def load_campaign(path: str | Path, scale: str | None = None) -> Campaign:
    """Reads and validates the campaign file at ``path`` with ``[scale.<scale>]`` applied."""
    file = str(path)
    try:
        raw_text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise CampaignError(file, "", f"cannot read the campaign file: {exc.strerror}") from None
    try:
        doc = tomllib.loads(raw_text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(file, "", f"not valid TOML: {exc}") from None

    for section, value in doc.items():
        if section not in SECTIONS:
            raise CampaignError(file, section, f"unknown table; expected one of {', '.join(SECTIONS)}", value)
    scales = Table(doc.pop("scale", {}), "scale", file).data
    if scale is not None and scale not in scales:
        defined = ", ".join(scales) if scales else "none"
        raise CampaignError(file, f"scale.{scale}", f"no such scale table (--scale {scale}); the file defines: {defined}")
    for other in scales:  # every scale of a valid file is valid, not only the one asked for
        if other != scale:
            _validated(copy.deepcopy(doc), file, raw_text, other, scales)
    return _validated(doc, file, raw_text, scale, scales)


def _scale_lineage(scales: dict, scale: str, file: str) -> list[str]:
    """The scale tables ``[scale.<scale>]`` is made of, the one it extends first and itself last.

    A scale table may name another with ``extends = "NAME"``: it is that scale (itself perhaps an
    extension) with its own keys merged over it, so that a variant states only what it changes.
    """
    lineage = [scale]
    while True:
        table = scales[lineage[-1]]
        if not isinstance(table, dict) or EXTENDS not in table:
            return lineage[::-1]
        parent = table[EXTENDS]
        where = f"scale.{lineage[-1]}.{EXTENDS}"
        if not isinstance(parent, str) or parent not in scales:
            defined = ", ".join(s for s in scales if s != lineage[-1]) or "none"
            raise CampaignError(file, where, f"must name another scale table of the file (it defines: {defined})",
                                parent)
        if parent in lineage:
            cycle = " -> ".join([*lineage[lineage.index(parent):], parent])
            raise CampaignError(file, where, f"scales may not extend themselves, directly or in a cycle ({cycle})",
                                parent)
        lineage.append(parent)


def _validated(doc: dict, file: str, raw_text: str, scale: str | None, scales: dict) -> Campaign:
    """The Campaign of the parsed file ``doc`` with ``[scale.<scale>]`` (and what it extends) merged in."""
    written_by: dict[str, str] = {}  # overridden key path -> the scale table whose value it holds
    for layer in _scale_lineage(scales, scale, file) if scale is not None else []:
        overrides = Table(scales[layer], f"scale.{layer}", file)
        for section in overrides.data:
            if section not in SCALABLE and section != EXTENDS:
                overrides.fail(section, f"a scale overrides only {', '.join(SCALABLE)} (and may name the scale "
                               f"it {EXTENDS})", overrides.data[section])
        _merge(doc, {k: v for k, v in overrides.data.items() if k != EXTENDS}, "", written_by, layer)

    def locate(key: str) -> str:
        parts = key.split(".")
        for end in range(len(parts), 0, -1):  # the key itself, else the table a scale replaced whole
            layer = written_by.get(".".join(parts[:end]))
            if layer is not None:
                return f"scale.{layer}.{key}"
        if any(o.startswith(key + ".") for o in written_by):
            return f"{key} (with [scale.{scale}] applied)"
        return key

    top = Table(doc, "", file, locate)
    info = top.table("campaign", required=True)
    name = info.take("name", lambda v: None if isinstance(v, str) and NAME.match(v) else
                     "must be a name of letters, digits, '_', '-' or '.' (it names the store directory)")
    description = info.take("description", text, "")
    replicas = info.take("replicas", whole(1))
    seed = info.take("seed", whole(0))
    info.done(["name", "description", "replicas", "seed"])

    base_raw = top.take("base")
    placement_raw = top.take("placement", default=None)
    mode, sweep = _parse_sweep(top.take("sweep", default={}), file, locate)
    points = tuple(_points(file, base_raw, placement_raw, mode, sweep, locate))
    analysis = _parse_analysis(top.take("analysis", default={}), file, locate, tuple(sweep))
    return Campaign(file=file, text=raw_text, scale=scale, name=name, description=description,
                    replicas=replicas, seed=seed, parameters=tuple(sweep), points=points,
                    analysis=analysis, scales=tuple(scales))


def _merge(doc: dict, overrides: dict, prefix: str, written_by: dict[str, str], layer: str) -> None:
    """Deep-merges ``overrides`` (scale ``layer``'s) into ``doc``: tables merge key by key, other values replace."""
    for key, value in overrides.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and isinstance(doc.get(key), dict):
            _merge(doc[key], value, path + ".", written_by, layer)
        else:
            doc[key] = copy.deepcopy(value)
            for inner in [k for k in written_by if k.startswith(path + ".")]:
                del written_by[inner]
            written_by[path] = layer


def _parse_sweep(raw: Any, file: str, locate) -> tuple[str, dict[str, list]]:
    """[sweep]: mode ("product" or "zip") and dotted keys under base or placement, each with a list of values."""
    table = Table(raw, "sweep", file, locate)
    mode = table.take("mode", choice("product", "zip"), "product")
    leaves: dict[str, Any] = {}

    def flatten(prefix: str, value: Any) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                flatten(f"{prefix}.{k}", v)
        else:
            leaves[prefix] = value

    for key, value in table.data.items():
        flatten(key, value)
    for key, values in leaves.items():
        where = locate(f"sweep.{key}")
        if key.split(".")[0] not in ("base", "placement") or "." not in key:
            raise CampaignError(file, where, "a swept key is a dotted key under base or placement, e.g. base.reynolds")
        if not isinstance(values, list) or not values:
            raise CampaignError(file, where, "must be a non-empty list of values", values)
        for i, v in enumerate(values):
            if v in values[:i]:
                raise CampaignError(file, where, f"lists the value {v!r} twice (two identical sweep points)", values)
    if mode == "zip" and len({len(v) for v in leaves.values()}) > 1:
        lengths = ", ".join(f"{k} has {len(v)}" for k, v in leaves.items())
        raise CampaignError(file, locate("sweep.mode"), f"zip needs lists of equal length ({lengths})", mode)
    return mode, leaves


def _points(file, base_raw, placement_raw, mode, sweep, locate):
    """Validated sweep points: [base] and [placement] with each point's values set."""
    keys = list(sweep)
    if not keys:
        combos = [()]
    elif mode == "product":
        combos = list(itertools.product(*(range(len(sweep[k])) for k in keys)))
    else:
        combos = [(i,) * len(keys) for i in range(len(sweep[keys[0]]))]
    for combo in combos:
        doc = {"base": copy.deepcopy(base_raw), "placement": copy.deepcopy(placement_raw)}
        parameters = {}
        for key, i in zip(keys, combo):
            value = sweep[key][i]
            parameters[key] = value
            _set_dotted(doc, key, copy.deepcopy(value), file, locate(f"sweep.{key}"))

        def point_locate(key: str, _combo=combo) -> str:
            for swept, i in zip(keys, _combo):
                if key == swept or key.startswith(swept + "."):
                    return f"{locate('sweep.' + swept)}[{i}]"
            return locate(key)

        base = _parse_base(doc["base"], file, point_locate)
        placement = None if doc["placement"] is None else _parse_placement(doc["placement"], file, point_locate)
        if base.body is not None and placement is None:
            raise CampaignError(file, point_locate("placement"), "is required when base.body is given")
        if placement is not None and base.body is None:
            raise CampaignError(file, point_locate("base.body"), "is required when [placement] is given")
        if placement is not None and placement.lateral_position is not None and base.domain == "duct":
            raise CampaignError(file, point_locate("placement.lateral_position"),
                                "a lateral position is r/R (pipe) or y/w (channel); a duct has none")
        yield Point(parameters=parameters, base=base, placement=placement, locate=point_locate)


def _set_dotted(doc: dict, key: str, value: Any, file: str, where: str) -> None:
    parts = key.split(".")
    node = doc
    for part in parts[:-1]:
        if node.get(part) is None:
            node[part] = {}
        if not isinstance(node[part], dict):
            raise CampaignError(file, where, f"{part} is not a table here, so {key} cannot be set")
        node = node[part]
    node[parts[-1]] = value


# ------------------------------------------------------------------ [base]
def _alternative(table: Table, names: tuple[str, ...], check, required: bool = True) -> tuple[str, Any] | None:
    key = table.one_of(*names, required=required)
    return None if key is None else (key, table.take(key, check))


def _parse_base(raw: Any, file: str, locate) -> BaseSpec:
    from solver.config import FluidConfig, HealthConfig, TimeConfig

    t = Table(raw, "base", file, locate)
    domain = t.take("domain", choice(*DOMAINS))
    size_key = "radius" if domain == "pipe" else "width"
    other = "width" if domain == "pipe" else "radius"
    if t.has(other):
        t.fail(other, f"a {domain} domain has a {size_key}, not a {other}", t.data[other])
    size = t.take(size_key, positive)
    key = t.one_of("spacing", "markers_across", "markers_per_body_radius")
    resolution = (key, t.take(key, whole(1) if key == "markers_across" else positive))
    if key == "markers_across" and domain == "pipe" and resolution[1] % 2:
        t.fail(key, "must be even for a pipe (markers across the diameter; R is a whole number of spacings)", resolution[1])
    length = _alternative(t, ("length", "length_in_body_radii"), positive, required=False)
    depth = None
    if domain == "channel":
        depth = _alternative(t, ("depth", "depth_in_body_radii"), positive, required=False)
    for key in ("depth", "depth_in_body_radii", "bottom_wall_velocity", "top_wall_velocity"):
        if domain != "channel" and t.has(key):
            t.fail(key, "applies to a channel domain only", t.data[key])
    walls = (t.take("bottom_wall_velocity", number, 0.0), t.take("top_wall_velocity", number, 0.0))
    flow = None
    key = t.one_of("reynolds", "body_force", required=False)
    if key == "reynolds":
        flow = (key, t.take(key, positive))
        if any(walls):
            t.fail(key, "sets the body force of a flow between walls at rest; give body_force with sliding walls", flow[1])
    elif key == "body_force":
        value = t.take(key, lambda v: None if is_number(v) or not vector(3)(v) else
                        "must be a number (the x-component) or a list of 3 numbers [m/s^2]")
        flow = (key, tuple(float(v) for v in ([value, 0.0, 0.0] if is_number(value) else value)))
    options = {k: t.take(k, check) for k, check in BASE_OPTIONS.items() if t.has(k)}

    fluid = _passthrough(t.table("fluid"), FluidConfig, choices={"kernel": KERNELS})
    time_table = t.table("time", required=True)
    end_time = _alternative(time_table, ("end_time", "end_time_star"), positive)
    sample_interval = _alternative(time_table, ("sample_interval", "sample_interval_star"), positive)
    time = _passthrough(time_table, TimeConfig, exclude=("end_time", "sample_interval"),
                        extra=["end_time", "end_time_star", "sample_interval", "sample_interval_star"],
                        choices={"integrator": INTEGRATORS})
    health = _passthrough(t.table("health"), HealthConfig)
    body_table = t.table("body")
    body = None if body_table is None else _parse_body(body_table)
    if body is not None and body.shape == "cylinder" and domain != "channel":
        body_table.fail("shape", "a cylinder spans the periodic depth of a channel domain only", "cylinder")
    if resolution[0] == "markers_per_body_radius" and body is None:
        t.fail("markers_per_body_radius", "needs a [base.body] (whose smallest semi-axis is the body radius)", resolution[1])
    for key, value in (length or (None, None), depth or (None, None)):
        if key and key.endswith("_in_body_radii") and body is None:
            t.fail(key, "needs a [base.body] (whose smallest semi-axis is the body radius)", value)
    t.done(["domain", size_key, "spacing", "markers_across", "markers_per_body_radius", "length",
            "length_in_body_radii", "reynolds", "body_force", "fluid", "time", "health", "body", *BASE_OPTIONS]
           + (["depth", "depth_in_body_radii", "bottom_wall_velocity", "top_wall_velocity"] if domain == "channel" else []))
    return BaseSpec(domain=domain, size=float(size), resolution=resolution, length=length, depth=depth, flow=flow,
                    wall_velocities=(float(walls[0]), float(walls[1])), end_time=end_time,
                    sample_interval=sample_interval, fluid=fluid, time=time, health=health, options=options, body=body)


def _passthrough(table: Table | None, part: type, exclude=(), extra=(), choices=None) -> dict[str, Any]:
    """The keys of a table that mirror a solver dataclass ``part``, type-checked from its annotations;
    ``choices``: the allowed values of its text fields, by name."""
    if table is None:
        return {}
    choices = choices or {}
    fields = [f for f in dataclasses.fields(part) if f.name not in exclude]
    values = {}
    for f in fields:
        if table.has(f.name):
            rule = (choice(*choices[f.name]) if f.name in choices else whole(1) if f.type == "int"
                    else boolean if f.type == "bool" else number)
            values[f.name] = table.take(f.name, rule)
    table.done([f.name for f in fields] + list(extra))
    return values


def _parse_body(t: Table) -> BodySpec:
    shape = t.take("shape", choice(*SHAPES))
    if shape == "ellipsoid":
        for key in ("radius", "radius_ratio"):
            if t.has(key):
                t.fail(key, "an ellipsoid has three semi-axes: give radii or radii_ratio", t.data[key])
        key, value = _alternative(t, ("radii", "radii_ratio"), vector(3, positive, "numbers > 0"))
        value = tuple(float(v) for v in value)
    else:
        for key in ("radii", "radii_ratio"):
            if t.has(key):
                t.fail(key, f"a {shape} has one radius: give radius or radius_ratio", t.data[key])
        key, value = _alternative(t, ("radius", "radius_ratio"), positive)
        key, value = ("radii" if key == "radius" else "radii_ratio"), (float(value),) * 3
    if key == "radii_ratio" and max(value) >= 1:
        written = "radii_ratio" if shape == "ellipsoid" else "radius_ratio"
        t.fail(written, "a body is smaller than the pipe radius or channel width: ratios must be < 1",
               list(value) if shape == "ellipsoid" else value[0])
    motion = t.take("motion", choice(*MOTIONS), "free")
    start = t.take("start", choice(*BODY_STARTS), "with_fluid")
    density = _alternative(t, ("density", "density_ratio"), positive, required=False)
    t.done(["shape", "radius", "radius_ratio", "radii", "radii_ratio", "motion", "start", "density", "density_ratio"])
    return BodySpec(shape=shape, radii=value if key == "radii" else None,
                    radii_ratio=value if key == "radii_ratio" else None, motion=motion, start=start,
                    density=float(density[1]) if density and density[0] == "density" else None,
                    density_ratio=float(density[1]) if density and density[0] == "density_ratio" else None)


# ------------------------------------------------------------------ [placement]
def _parse_placement(raw: Any, file: str, locate) -> PlacementSpec:
    t = Table(raw, "placement", file, locate)
    key = t.one_of("bodies", "volume_fraction")
    value = t.take(key)
    if key == "bodies":
        if isinstance(value, list):
            if len(value) != 2 or whole(1)(value[0]) or whole(1)(value[1]):
                t.fail(key, "a range is a list of two whole numbers [min, max], each >= 1", value)
            if value[0] > value[1]:
                t.fail(key, f"range [{value[0]}, {value[1]}] has min > max")
            value = (value[0], value[1])
        elif whole(1)(value):
            t.fail(key, "must be a whole number >= 1 or a range [min, max]", value)
    elif fraction(value):
        t.fail(key, "must be a number in (0, 1)", value)
    gap = _alternative(t, ("gap", "gap_in_spacings"), non_negative, required=False) or ("gap_in_spacings", 1.0)
    lateral = t.take("lateral_position", lambda v: None if is_number(v) and 0 <= v < 1 else "must be a number in [0, 1)", None)
    t.done(["bodies", "volume_fraction", "gap", "gap_in_spacings", "lateral_position"])
    return PlacementSpec(count=(key, value), gap=(gap[0], float(gap[1])),
                         lateral_position=None if lateral is None else float(lateral))


# ------------------------------------------------------------------ [analysis]
def _parse_analysis(raw: Any, file: str, locate, parameters: tuple[str, ...]) -> dict[str, Any]:
    """[analysis], checked against docs/data-format.md and returned as written."""
    t = Table(raw, "analysis", file, locate)
    out = dict(t.data)
    def window(v):
        return None if is_number(v) and 0 < v <= 1 else "must be a number in (0, 1]"

    checks = {
        "sections": list_of(lambda v: non_negative(v), "numbers >= 0"),
        "times": list_of(lambda v: non_negative(v), "numbers >= 0 [s]"),
        "bins": whole(2),
        "confidence": fraction,
        "bootstrap_method": choice("bca", "percentile"),
        "resamples": whole(100),
        "reference": list_of(text, "strings (reference data set names)"),
        "figures": list_of(choice(*FIGURES), f"figure names: {', '.join(FIGURES)}"),
        "parameter": text,
        "equilibrium_window": window,
        "lift_window": window,
    }
    for key, check in checks.items():
        if t.has(key):
            t.take(key, check)
    t.done(list(checks))
    if "parameter" in out and out["parameter"] not in parameters:
        swept = ", ".join(parameters) if parameters else "none"
        raise CampaignError(file, locate("analysis.parameter"), f"must be one of the swept keys ({swept})", out["parameter"])
    return out
