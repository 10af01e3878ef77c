"""SimulationConfig: one validated, frozen description of a run, in SI units, with a JSON round trip.

Coordinates: the flow (and every periodic pipe or duct axis) runs along x. A channel has its walls
at y = 0 and y = width; a pipe's axis is the line y = z = 0. Invalid values raise ``ValueError``
naming the field (as a dotted path) and the rule it breaks.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

#: Fewest fluid markers across the narrowest wall-bounded dimension that the solver accepts.
MIN_MARKERS_ACROSS = 8

#: Cell width of the neighbour grid as a multiple of the kernel support (the margin lets markers
#: move within one time step without leaving the 27-cell stencil built at its start).
CELL_MARGIN = 1.05

#: Kernel support of both kernels (FluidConfig.kernel: the cubic spline of Eq. 1 and Wendland C2), in
#: smoothing lengths (kappa).
KERNEL_SUPPORT_RATIO = 2.0


def _fail(path: str, rule: str, value: Any) -> None:
    raise ValueError(f"{path}: {rule} (got {value!r})")


def _positive(path: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        _fail(path, "must be a finite number > 0", value)


def _in_range(path: str, value: float, lo: float, hi: float) -> None:
    if not (isinstance(value, (int, float)) and lo <= value <= hi):
        _fail(path, f"must lie in [{lo}, {hi}]", value)


def _whole_multiple(path: str, length: float, spacing: float) -> int:
    """Number of marker spacings in ``length``; it must be a whole number (relative tolerance 1e-6)."""
    n = round(length / spacing)
    if n < 1 or abs(n * spacing - length) > 1e-6 * length:
        _fail(path, f"must be a whole multiple of the marker spacing {spacing:g} m", length)
    return n


@dataclass(frozen=True)
class ChannelDomain:
    """Plane channel: walls at y = 0 and y = width, periodic along x (flow) and z.

    Either wall may slide along x (plane Couette flow).

    width: wall gap w [m]; length: periodic extent along x [m]; depth: periodic extent along z [m];
    bottom_wall_velocity, top_wall_velocity: x-velocity of the walls at y = 0 and y = w [m/s].
    """

    width: float
    length: float
    depth: float
    bottom_wall_velocity: float = 0.0
    top_wall_velocity: float = 0.0
    kind: ClassVar[str] = "channel"
    periodic: ClassVar[tuple[bool, bool, bool]] = (True, False, True)


@dataclass(frozen=True)
class PipeDomain:
    """Periodic pipe of circular cross-section, axis along x through y = z = 0.

    radius: pipe radius R [m]; length: periodic extent along the axis [m].
    """

    radius: float
    length: float
    kind: ClassVar[str] = "pipe"
    periodic: ClassVar[tuple[bool, bool, bool]] = (True, False, False)


@dataclass(frozen=True)
class DuctDomain:
    """Square duct: walls at y = 0, y = width, z = 0, z = width; periodic along x.

    width: side of the square cross-section [m]; length: periodic extent along x [m].
    """

    width: float
    length: float
    kind: ClassVar[str] = "duct"
    periodic: ClassVar[tuple[bool, bool, bool]] = (True, False, False)


@dataclass(frozen=True)
class BoxDomain:
    """Fully periodic box with no walls, spanning [0, size) along each axis.

    size: extents along x, y, z [m].
    """

    size: tuple[float, float, float]
    kind: ClassVar[str] = "box"
    periodic: ClassVar[tuple[bool, bool, bool]] = (True, True, True)


Domain = ChannelDomain | PipeDomain | DuctDomain | BoxDomain
DOMAIN_KINDS: dict[str, type] = {d.kind: d for d in (ChannelDomain, PipeDomain, DuctDomain, BoxDomain)}


@dataclass(frozen=True)
class FluidConfig:
    """Weakly compressible Newtonian fluid (paper section 2.1).

    density: reference density rho_0 [kg/m^3]; viscosity: dynamic viscosity mu [Pa s];
    sound_speed_factor: k in c_s = k V_max (Eq. 7 and the text after it) [1];
    reference_velocity: V_max [m/s]; None takes the analytical maximum of the driven laminar flow;
    eos_exponent: gamma of the Tait equation, Eq. 7 [1];
    viscous_regularisation: epsilon of the Morris viscous term, Eq. 6 [1];
    xsph: zeta of the XSPH correction, Eq. 11 [1];
    background_pressure: constant added to the Tait pressure [Pa] (0 is Eq. 7 as written);
    density_diffusion: delta of the Molteni & Colagrossi density diffusion term added to Eq. 4
    (solver.kernels.sph.fluid_rates) [1]; 0, the default, is the paper's scheme, 0.1 their value;
    conserve_volume: after every density re-initialisation (Eq. 9), scale each run's fluid
    densities by one factor so that its SPH volume sum m / rho stays its initial volume
    (solver.kernels.volume). The fluid of a closed periodic box keeps its volume, yet the density
    error of Eqs. 4 and 9 drifts (+0.3% in cylinder_2d by t* = 4), and with it the mean pressure,
    by c_s^2 rho_0 times the drift; the uniform part of the pressure moves a body near a wall
    through the discretisation's error (README, "The mean pressure"). False, the default, is the
    paper's scheme;
    kernel: the SPH kernel W, of support 2h for either (solver.kernels.sph.kernel_value):
    "cubic_spline", the default, is the paper's Eq. 1; "wendland_c2" is Wendland C2, which unlike a
    B-spline has no pairing instability (fluid markers clumping in pairs in long runs) at any
    neighbour number (Dehnen & Aly 2012, MNRAS 425, 1068), and whose gradient stays finite where
    two markers meet.
    """

    density: float = 1000.0
    viscosity: float = 1.0e-3
    sound_speed_factor: float = 10.0
    reference_velocity: float | None = None
    eos_exponent: float = 7.0
    viscous_regularisation: float = 0.01
    xsph: float = 0.5
    background_pressure: float = 0.0
    density_diffusion: float = 0.0
    conserve_volume: bool = False
    kernel: str = "cubic_spline"

    @property
    def kinematic_viscosity(self) -> float:
        """nu = mu / rho_0 [m^2/s]."""
        return self.viscosity / self.density


@dataclass(frozen=True)
class TimeConfig:
    """Time integration and sampling (paper section 2.5).

    end_time: simulated time at which the run stops [s]; sample_interval: time between samples of
    the observables [s]; courant, viscous_number, force_number: safety factors of the acoustic
    (C h / (c_s + |v|max)), viscous (C h^2 / nu) and force (C sqrt(h / |a|max)) time step limits [1];
    fixed_time_step: a time step to use instead of the adaptive one [s] (None: adaptive);
    density_reinit_interval: steps between density re-initialisations by Eq. 9 [1];
    control_interval: steps between time-step updates and health checks [1];
    integrator: "midpoint" (the paper's second-order Runge-Kutta, two rate evaluations a step) or
    "adams_bashforth3" (one evaluation a step; solver.integrator says what it costs and buys).
    """

    end_time: float
    sample_interval: float
    courant: float = 0.25
    viscous_number: float = 0.125
    force_number: float = 0.25
    fixed_time_step: float | None = None
    density_reinit_interval: int = 10
    control_interval: int = 10
    integrator: str = "midpoint"


@dataclass(frozen=True)
class HealthConfig:
    """Bounds past which a run stops with SimulationDiverged.

    max_density_deviation: bound on max |rho/rho_0 - 1| [1];
    max_mach: bound on |v|max / c_s [1];
    max_time_step_ratio: bound on the time step used over the stability limit of the current state [1].
    """

    max_density_deviation: float = 0.1
    max_mach: float = 0.5
    max_time_step_ratio: float = 1.5


INITIAL_VELOCITIES = ("rest", "steady")
INTEGRATORS = ("midpoint", "adams_bashforth3")
KERNELS = ("cubic_spline", "wendland_c2")
BODY_MOTIONS = ("free", "no_rotation", "fixed", "lateral_held", "lateral_held_no_rotation")

#: Fewest marker spacings per body radius (the smallest semi-axis) the solver accepts.
MIN_MARKERS_PER_BODY_RADIUS = 2.0


@dataclass(frozen=True)
class BodyConfig:
    """A rigid body in the flow (paper sections 2.2-2.4).

    shape: "sphere", "ellipsoid" or "cylinder" (see solver.shapes; a cylinder's axis is z and it
    spans a channel's periodic depth); radii: semi-axes along the body's own x, y, z [m] (all
    equal for a sphere or a cylinder); position: centre [m]; orientation: unit quaternion
    (x, y, z, w) taking body-frame vectors to the world frame;
    velocity [m/s], angular_velocity [rad/s]: initial values, world frame; None takes the initial
    flow's velocity at the centre and half its vorticity there (a body moving with the fluid);
    motion: "free", "no_rotation" (angular velocity held at zero), "fixed" (held in place; it
    reports the hydrodynamic force and torque), "lateral_held" (its lateral position held: it
    moves along the flow, x, and rotates freely, and the lateral force it reports is the lift at
    that position; a sweep of such runs gives the lift profile, whose zero crossing is the stable
    position) or "lateral_held_no_rotation" (the same without rotation); density: [kg/m^3], None for the fluid's
    (neutrally buoyant).
    """

    shape: str
    radii: tuple[float, float, float]
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    velocity: tuple[float, float, float] | None = None
    angular_velocity: tuple[float, float, float] | None = None
    motion: str = "free"
    density: float | None = None

    def __post_init__(self) -> None:
        for name in ("radii", "position", "orientation", "velocity", "angular_velocity"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, tuple(float(c) for c in value))

    @classmethod
    def sphere(cls, radius: float, position, **kwargs) -> "BodyConfig":
        """A sphere of ``radius`` [m] centred at ``position`` [m]."""
        return cls(shape="sphere", radii=(radius, radius, radius), position=position, **kwargs)

    @classmethod
    def cylinder(cls, radius: float, position, **kwargs) -> "BodyConfig":
        """A circular cylinder of ``radius`` [m] along z through ``position`` [m]."""
        return cls(shape="cylinder", radii=(radius, radius, radius), position=position, **kwargs)


@dataclass(frozen=True)
class SimulationConfig:
    """Everything that defines a run.

    domain: the flow geometry; fluid: fluid properties; spacing: initial marker spacing dx [m];
    smoothing_ratio: h / dx, with h the smoothing length of Eq. 1 [1];
    body_force: body acceleration f driving the flow, Eq. 5 [m/s^2];
    time, health: integration, sampling and divergence bounds;
    initial_velocity: "rest" (fluid at rest) or "steady" (the analytical steady laminar profile);
    profile_bins: bins of the sampled velocity profile (None: one per marker layer);
    seed: seed of the run's random numbers; jitter: amplitude of a uniform random displacement of
    the initial fluid markers, as a fraction of dx [1];
    bodies: the rigid bodies; lubrication_cutoff: Delta_c of Eqs. 18-19 [m] (None: one spacing);
    hold_flow_rate: adjust the driving acceleration every step so that the bulk velocity stays at
    the laminar mean velocity V of ``body_force`` (the V of Re and t*), instead of holding the
    force (solver.driving); it starts from the steady profile, at V.
    """

    #: Options added after run ids were first handed out (dotted paths), left out of the JSON at
    #: their default so that the runs of existing campaigns keep their ids and checkpoints.
    LATER_OPTIONS: ClassVar[dict[str, Any]] = {"hold_flow_rate": False, "time.integrator": "midpoint",
                                                   "fluid.density_diffusion": 0.0, "fluid.conserve_volume": False,
                                                   "fluid.kernel": "cubic_spline"}

    domain: Domain
    time: TimeConfig
    spacing: float
    fluid: FluidConfig = field(default_factory=FluidConfig)
    smoothing_ratio: float = 1.4
    body_force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    health: HealthConfig = field(default_factory=HealthConfig)
    initial_velocity: str = "rest"
    profile_bins: int | None = None
    seed: int = 0
    jitter: float = 0.0
    bodies: tuple[BodyConfig, ...] = ()
    lubrication_cutoff: float | None = None
    hold_flow_rate: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "body_force", tuple(float(c) for c in self.body_force))
        object.__setattr__(self, "bodies", tuple(self.bodies))
        if isinstance(self.domain, BoxDomain):
            object.__setattr__(self.domain, "size", tuple(float(c) for c in self.domain.size))
        _validate(self)

    # ----------------------------------------------------------------- derived quantities
    @property
    def smoothing_length(self) -> float:
        """h [m]."""
        return self.smoothing_ratio * self.spacing

    @property
    def kernel_support(self) -> float:
        """kappa h, the radius of the kernel's support [m]."""
        return KERNEL_SUPPORT_RATIO * self.smoothing_length

    @property
    def wall_layers(self) -> int:
        """Layers of wall markers: enough to fill one kernel support."""
        return math.ceil(self.kernel_support / self.spacing - 1e-9)

    @property
    def lubrication_range(self) -> float:
        """Delta_c, the gap below which lubrication acts [m]."""
        return self.spacing if self.lubrication_cutoff is None else self.lubrication_cutoff

    @cached_property
    def reference_velocity(self) -> float:
        """V_max used for the speed of sound [m/s] (computed once: the time-step limits ask for it often)."""
        from .dimensionless import laminar_max_velocity

        if self.fluid.reference_velocity is not None:
            return self.fluid.reference_velocity
        return laminar_max_velocity(self.domain, self.fluid, self.body_force)

    @property
    def sound_speed(self) -> float:
        """c_s = k V_max [m/s]."""
        return self.fluid.sound_speed_factor * self.reference_velocity

    # ----------------------------------------------------------------- JSON
    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["domain"] = {"kind": self.domain.kind, **dataclasses.asdict(self.domain)}
        for path, default in self.LATER_OPTIONS.items():
            *parents, name = path.split(".")
            part = d
            for parent in parents:
                part = part[parent]
            if part[name] == default:
                del part[name]
        return d

    def to_json(self, **kwargs: Any) -> str:
        return json.dumps(self.to_dict(), **kwargs)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "SimulationConfig":
        data = dict(data)
        domain = dict(_require(data, "domain", dict, "domain"))
        kind = domain.pop("kind", None)
        if kind not in DOMAIN_KINDS:
            _fail("domain.kind", f"must be one of {', '.join(DOMAIN_KINDS)}", kind)
        data["domain"] = _build(DOMAIN_KINDS[kind], domain, "domain")
        data["time"] = _build(TimeConfig, _require(data, "time", dict, "time"), "time")
        for name, part in (("fluid", FluidConfig), ("health", HealthConfig)):
            if name in data:
                data[name] = _build(part, _require(data, name, dict, name), name)
        if "body_force" in data:
            data["body_force"] = tuple(data["body_force"])
        if "bodies" in data:
            data["bodies"] = tuple(_build(BodyConfig, b, f"bodies[{k}]") for k, b in enumerate(data["bodies"]))
        return _build(cls, data, "")

    @classmethod
    def from_json(cls, text: str) -> "SimulationConfig":
        return cls.from_dict(json.loads(text))

    def replace(self, **changes: Any) -> "SimulationConfig":
        """A copy with some fields changed, validated again."""
        return dataclasses.replace(self, **changes)


def _require(data: dict, key: str, kind: type, path: str) -> Any:
    if key not in data:
        _fail(path, "is required", None)
    if not isinstance(data[key], kind):
        _fail(path, f"must be a {kind.__name__}", data[key])
    return data[key]


def _build(cls: type, data: dict[str, Any], path: str) -> Any:
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            _fail(f"{path}.{key}".lstrip("."), f"unknown field; expected one of {', '.join(sorted(names))}", data[key])
    try:
        return cls(**data)
    except TypeError as exc:
        raise ValueError(f"{path or 'config'}: {exc}") from None


def _validate(c: SimulationConfig) -> None:
    f = c.fluid
    _positive("fluid.density", f.density)
    _positive("fluid.viscosity", f.viscosity)
    _positive("fluid.sound_speed_factor", f.sound_speed_factor)
    _positive("fluid.eos_exponent", f.eos_exponent)
    _positive("fluid.viscous_regularisation", f.viscous_regularisation)
    _in_range("fluid.xsph", f.xsph, 0.0, 1.0)
    _in_range("fluid.density_diffusion", f.density_diffusion, 0.0, 1.0)
    if not isinstance(f.conserve_volume, bool):
        _fail("fluid.conserve_volume", "must be true or false", f.conserve_volume)
    if f.reference_velocity is not None:
        _positive("fluid.reference_velocity", f.reference_velocity)
    if not (math.isfinite(f.background_pressure) and f.background_pressure >= 0):
        _fail("fluid.background_pressure", "must be a finite number >= 0 [Pa]", f.background_pressure)
    if f.kernel not in KERNELS:
        _fail("fluid.kernel", f"must be one of {', '.join(KERNELS)}", f.kernel)

    _positive("spacing", c.spacing)
    _in_range("smoothing_ratio", c.smoothing_ratio, 1.0, 2.0)
    if len(c.body_force) != 3 or not all(math.isfinite(a) for a in c.body_force):
        _fail("body_force", "must be three finite components [m/s^2]", c.body_force)
    if c.initial_velocity not in INITIAL_VELOCITIES:
        _fail("initial_velocity", f"must be one of {', '.join(INITIAL_VELOCITIES)}", c.initial_velocity)
    if c.profile_bins is not None and (not isinstance(c.profile_bins, int) or c.profile_bins < 1):
        _fail("profile_bins", "must be a whole number >= 1 or None", c.profile_bins)
    if not isinstance(c.seed, int) or c.seed < 0:
        _fail("seed", "must be a whole number >= 0", c.seed)
    _in_range("jitter", c.jitter, 0.0, 0.25)

    t = c.time
    _positive("time.end_time", t.end_time)
    _positive("time.sample_interval", t.sample_interval)
    for name in ("courant", "viscous_number", "force_number"):
        _in_range(f"time.{name}", getattr(t, name), 1e-6, 1.0)
    if t.fixed_time_step is not None:
        _positive("time.fixed_time_step", t.fixed_time_step)
    for name in ("density_reinit_interval", "control_interval"):
        if not isinstance(getattr(t, name), int) or getattr(t, name) < 1:
            _fail(f"time.{name}", "must be a whole number >= 1", getattr(t, name))
    if t.integrator not in INTEGRATORS:
        _fail("time.integrator", f"must be one of {', '.join(INTEGRATORS)}", t.integrator)

    h = c.health
    _positive("health.max_density_deviation", h.max_density_deviation)
    _positive("health.max_mach", h.max_mach)
    _positive("health.max_time_step_ratio", h.max_time_step_ratio)

    _validate_domain(c)
    if c.lubrication_cutoff is not None:
        _positive("lubrication_cutoff", c.lubrication_cutoff)
    _validate_bodies(c)
    _validate_driving(c)
    if c.fluid.reference_velocity is None and not c.reference_velocity > 0:
        _fail(
            "fluid.reference_velocity",
            "must be given when neither a body force nor a moving wall sets the flow's velocity scale",
            None,
        )


def _validate_driving(c: SimulationConfig) -> None:
    if not isinstance(c.hold_flow_rate, bool):
        _fail("hold_flow_rate", "must be true or false", c.hold_flow_rate)
    if not c.hold_flow_rate:
        return
    if isinstance(c.domain, BoxDomain):
        _fail("hold_flow_rate", "needs a channel, pipe or duct (a box has no laminar mean velocity to hold)", True)
    if not c.body_force[0] > 0:
        _fail("hold_flow_rate", "holds the mean velocity of body_force along x, which must be > 0", c.body_force)
    if c.initial_velocity != "steady":
        _fail("hold_flow_rate", "starts from the steady laminar profile, whose mean velocity it holds; "
                                "set initial_velocity = \"steady\"", c.initial_velocity)


def _validate_domain(c: SimulationConfig) -> None:
    d, dx = c.domain, c.spacing
    cell = CELL_MARGIN * c.kernel_support

    def periodic_extent(path: str, length: float) -> None:
        _positive(path, length)
        _whole_multiple(path, length, dx)
        if length < 3 * cell:
            _fail(path, f"a periodic extent must span at least 3 neighbour cells, 3 x {cell:.4g} m", length)

    def across(path: str, length: float, markers: int) -> None:
        if markers < MIN_MARKERS_ACROSS:
            _fail(path, f"spans {markers} marker spacings, fewer than the minimum {MIN_MARKERS_ACROSS}", length)

    if isinstance(d, ChannelDomain):
        _positive("domain.width", d.width)
        across("domain.width", d.width, _whole_multiple("domain.width", d.width, dx))
        periodic_extent("domain.length", d.length)
        periodic_extent("domain.depth", d.depth)
        for name in ("bottom_wall_velocity", "top_wall_velocity"):
            if not math.isfinite(getattr(d, name)):
                _fail(f"domain.{name}", "must be finite [m/s]", getattr(d, name))
    elif isinstance(d, PipeDomain):
        _positive("domain.radius", d.radius)
        across("domain.radius", d.radius, 2 * _whole_multiple("domain.radius", d.radius, dx))
        periodic_extent("domain.length", d.length)
    elif isinstance(d, DuctDomain):
        _positive("domain.width", d.width)
        across("domain.width", d.width, _whole_multiple("domain.width", d.width, dx))
        periodic_extent("domain.length", d.length)
    elif isinstance(d, BoxDomain):
        if len(d.size) != 3:
            _fail("domain.size", "must have three extents [m]", d.size)
        for axis, length in zip("xyz", d.size):
            periodic_extent(f"domain.size.{axis}", length)
    else:
        _fail("domain", f"must be one of {', '.join(DOMAIN_KINDS)} domains", d)


def _validate_bodies(c: SimulationConfig) -> None:
    from . import shapes

    d, dx = c.domain, c.spacing
    for k, b in enumerate(c.bodies):
        path = f"bodies[{k}]"
        if not isinstance(b, BodyConfig):
            _fail(path, "must be a BodyConfig", b)
        if b.shape not in shapes.SHAPES:
            _fail(f"{path}.shape", f"must be one of {', '.join(shapes.SHAPES)}", b.shape)
        if len(b.radii) != 3 or not all(math.isfinite(r) and r > 0 for r in b.radii):
            _fail(f"{path}.radii", "must be three finite semi-axes > 0 [m]", b.radii)
        if b.shape in ("sphere", "cylinder") and max(b.radii) - min(b.radii) > 1e-12 * max(b.radii):
            _fail(f"{path}.radii", f"must be equal for a {b.shape}", b.radii)
        if min(b.radii) / dx < MIN_MARKERS_PER_BODY_RADIUS:
            _fail(f"{path}.radii", f"the smallest semi-axis must span at least {MIN_MARKERS_PER_BODY_RADIUS:g} "
                                   f"marker spacings ({MIN_MARKERS_PER_BODY_RADIUS * dx:.4g} m)", b.radii)
        if b.shape == "cylinder" and not isinstance(d, ChannelDomain):
            _fail(f"{path}.shape", "a cylinder spans the periodic depth of a channel domain only", b.shape)
        if len(b.position) != 3 or not all(math.isfinite(p) for p in b.position):
            _fail(f"{path}.position", "must be three finite coordinates [m]", b.position)
        norm = math.sqrt(sum(q * q for q in b.orientation)) if len(b.orientation) == 4 else 0.0
        if abs(norm - 1.0) > 1e-6:
            _fail(f"{path}.orientation", "must be a unit quaternion (x, y, z, w)", b.orientation)
        if b.shape == "cylinder" and max(abs(b.orientation[0]), abs(b.orientation[1])) > 1e-9:
            _fail(f"{path}.orientation", "a cylinder may rotate about z only (its axis)", b.orientation)
        for name in ("velocity", "angular_velocity"):
            value = getattr(b, name)
            if value is not None and (len(value) != 3 or not all(math.isfinite(v) for v in value)):
                _fail(f"{path}.{name}", "must be three finite components or None", value)
        if b.motion not in BODY_MOTIONS:
            _fail(f"{path}.motion", f"must be one of {', '.join(BODY_MOTIONS)}", b.motion)
        if b.motion.startswith("lateral_held") and isinstance(c.domain, BoxDomain):
            _fail(f"{path}.motion", "a lateral position needs walls (a pipe, channel or duct), not a box", b.motion)
        if b.density is not None:
            _positive(f"{path}.density", b.density)
        _validate_body_fits(c, k, b)
    _validate_body_overlaps(c)


def _validate_body_fits(c: SimulationConfig, k: int, b: BodyConfig) -> None:
    """The body lies inside the fluid region, clear of every wall, and smaller than the periodic box."""
    from . import shapes

    d, path = c.domain, f"bodies[{k}]"
    ext = [shapes.half_extent(b.shape, b.radii, b.orientation, e) for e in np.eye(3)]
    lengths_by_axis = periodic_lengths(d)
    for axis, length in enumerate(lengths_by_axis):
        if length is None or (b.shape == "cylinder" and axis == 2):
            continue
        if not 0.0 <= b.position[axis] < length:
            _fail(f"{path}.position", f"its {'xyz'[axis]} must lie in [0, {length:g}) (the periodic box)", b.position)
        if 2 * ext[axis] + c.spacing > length:
            _fail(path, f"does not fit the domain: its extent along {'xyz'[axis]} plus one spacing "
                        f"exceeds the periodic length {length:g} m (it would touch its own periodic image)", b.radii)
    y, z = b.position[1], b.position[2]
    if isinstance(d, PipeDomain):
        reach = math.hypot(y, z) + shapes.extent_in_plane(b.shape, b.radii, b.orientation, 1, 2)
        if reach >= d.radius:
            _fail(path, f"overlaps the pipe wall: it reaches r = {reach:.4g} m, radius {d.radius:g} m", b.position)
    if isinstance(d, (ChannelDomain, DuctDomain)):
        for axis, coord in ((1, y), (2, z)) if isinstance(d, DuctDomain) else ((1, y),):
            if coord - ext[axis] <= 0.0 or coord + ext[axis] >= d.width:
                _fail(path, f"overlaps a wall: it spans {'xyz'[axis]} = {coord - ext[axis]:.4g} .. "
                            f"{coord + ext[axis]:.4g} m, walls at 0 and {d.width:g} m", b.position)


def periodic_lengths(d) -> list[float | None]:
    """Periodic extent of each axis, None where walls bound it."""
    if isinstance(d, BoxDomain):
        return list(d.size)
    if isinstance(d, ChannelDomain):
        return [d.length, None, d.depth]
    return [d.length, None, None]


def _validate_body_overlaps(c: SimulationConfig) -> None:
    """No two bodies' bounding spheres (cylinders: circles) intersect, under the minimum image."""
    from . import shapes

    bodies = c.bodies
    if len(bodies) < 2:
        return
    lengths = np.array([0.0 if length is None else length for length in periodic_lengths(c.domain)])
    centres = np.array([b.position for b in bodies], dtype=float)
    reach = np.array([shapes.bounding_radius(b.shape, b.radii) for b in bodies])
    planar = np.array([b.shape == "cylinder" for b in bodies])
    periodic = lengths > 0
    safe = np.where(periodic, lengths, 1.0)
    for i in range(len(bodies) - 1):
        sep = centres[i + 1:] - centres[i]
        sep = np.where(periodic, sep - safe * np.round(sep / safe), sep)
        sep[planar[i + 1:] | planar[i], 2] = 0.0
        dist = np.linalg.norm(sep, axis=1)
        hit = np.nonzero(dist <= reach[i] + reach[i + 1:])[0]
        if len(hit):
            j = i + 1 + int(hit[0])
            _fail(f"bodies[{i}]", f"overlaps bodies[{j}]: centres {dist[hit[0]]:.4g} m apart, "
                                  f"bounding radii sum {reach[i] + reach[j]:.4g} m", bodies[i].position)


def continuation_key(config: SimulationConfig) -> str:
    """The config as JSON without its end time: runs with equal keys differ only in how long they run."""
    data = json.loads(config.to_json(sort_keys=True))
    del data["time"]["end_time"]
    return json.dumps(data, sort_keys=True)
