"""One time step of fluid and bodies as a sequence of kernel launches (paper section 2.5), by one of two schemes.

``midpoint`` (the paper's explicit second-order Runge-Kutta, the default): rates at the step's
start advance the state half a step; rates at that midpoint advance the start state a whole step.
Fluid and bodies advance together within each stage: BCE markers are placed from the bodies'
state, the fluid's rates and the bodies' loads are computed from the same markers, then both
advance. Two rate evaluations a step.

``adams_bashforth3``: one rate evaluation a step. Velocities, densities and the bodies' velocities
and orientations take the third-order Adams-Bashforth combination of the rates now and of the two
steps before (weights for unequal steps from the quadratic through the three rates); positions
take x + dt u + dt^2 / 2 dv/dt (second order without a history). Why it may serve: a migration
run's step is the acoustic limit C h / (c_s + |v|max), under the midpoint rule 1/8 to 1/17 of the
viscous one, and for the acoustic modes (eigenvalues on the imaginary axis) this scheme damps
(|amplification| < 1 up to |dt lambda| = 0.72) where the midpoint rule grows slowly
(1 + (dt lambda)^4 / 8), so at the same C it takes half the evaluations. On the negative real axis
(viscous damping) it is stable to 6/11 instead of 2, so its viscous limit is 3/11 of the midpoint
rule's, less a margin of 0.7 that free spheres a few spacings across need
(ADAMS_BASHFORTH_VISCOUS_MARGIN): from a = 4 dx on the sphere at C = 0.6 that limit, not the
acoustic one, sets the step. The history goes when steps change length by more than
MAX_STEP_RATIO (the step before a sample time is cut short) and at the start: those steps take
first and second order. It is not the
paper's scheme; what it changes in a migration run is measured in README ("The time step").

Markers are re-binned and sorted by cell once per step; cells carry a margin over the kernel
support so the midpoint evaluation may use the same bins (and BCE markers may be binned up to a
step behind).

On a GPU, with ``capture``, the launches of a whole step are captured once into a CUDA graph and
replayed: a step of a small run is otherwise bound by the host's launch overhead (40 to 60
launches), not by the GPU. The time step (and the Adams-Bashforth weights) live in device arrays,
so one graph serves every time step; there are two graphs, a step with the density
re-initialisation and one without. The graphs replay the same kernels with the same arguments, and
on an H200 (2026-12-21, benchmarks/gpu_step_capture_session.sh) a captured run was the launched one
to the bit (tests/solver/test_integrator.py and test_driving.py; the Adams-Bashforth scheme's on
2026-12-22). Captured, a step of 3e4 markers took 0.93 ms instead of 1.72, of 1e6 markers 5.52
instead of 5.67 (reports/benchmarks/h200_captured_steps_daeac73.json); under the Adams-Bashforth
scheme 0.58 ms instead of 0.83 at 3e4 (h200_host_overhead_before_after.json). Capture stays off by
default: campaigns pack their runs into batches of up to 4e6 markers, where it gains 2-3%, and a
resumed run has not been compared captured on a GPU. Warp's capture on a CPU (1.19-1.20) misplaces
strided views such as the packed records' parts, so steps are captured on CUDA devices only.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .bodies import BodySystem, empty_body_geometry
from .driving import Driving
from .kernels import reduction, sph, volume
from .neighbours import CellList
from .state import DeviceMarkers

#: Force (rate) evaluations per time step of each scheme (TimeConfig.integrator).
EVALUATIONS_PER_STEP = {"midpoint": 2, "adams_bashforth3": 1}

#: The one-evaluation scheme's viscous limit below its real-axis interval's, for the coupling of a
#: free sphere's rotation with the fluid next to it: at 3/11 of the midpoint rule's exactly (nu dt / h^2
#: = 0.0341) the a = 6 dx sphere of single_sphere at C = 0.6 diverged twice within 1800 steps (H100,
#: 2026-12-22), where 0.0323 ran 78 600 steps at a = 5 dx. Smaller spheres need more: in a pipe of R = 20
#: dx an a = 2 dx sphere diverged at 0.0307 and ran 1000 steps at 0.0275; in R = 10 dx (a/R = 0.2) it
#: diverged at 0.0275 and ran 1000 steps at 0.0245; with its rotation held, or with no sphere (0.0341),
#: each ran (CPU, 2026-12-22). 0.7 of 3/11 is 0.0239, below every case that diverged.
ADAMS_BASHFORTH_VISCOUS_MARGIN = 0.7

#: Each scheme's stable interval on the negative real axis over the midpoint rule's (2), the
#: Adams-Bashforth scheme's (6/11) times its margin: it scales the viscous limit of the time step.
VISCOUS_STABILITY = {"midpoint": 1.0, "adams_bashforth3": ADAMS_BASHFORTH_VISCOUS_MARGIN * 3.0 / 11.0}

#: Consecutive steps whose lengths differ by more than this factor start the Adams-Bashforth history afresh.
MAX_STEP_RATIO = 2.0


def adams_bashforth_weights(step: float, previous: list[float]) -> tuple[float, float, float]:
    """Weights of the rates now and one and two steps back for a step of ``step`` [s] after the
    steps ``previous`` [s] (latest first; as many as the history holds, at most two): the integral
    over the step of the polynomial through the rates at those times, over ``step``. Constant
    steps give 23/12, -16/12, 5/12; one previous step 1 + r/2, -r/2 (r its ratio); none 1.

    With the rates at 0, -a and -(a + b) and the step h, the Lagrange basis integrates to
    1 + h (2h + 3 (2a + b)) / (6 a (a + b)), -h (2h + 3 (a + b)) / (6 a b) and
    h (2h + 3a) / (6 b (a + b)), in closed form: this runs on the host every step, where a general
    polynomial integral took 0.7 ms (as long as a GPU step of 3e4 markers).
    """
    h = step
    if not previous:
        return (1.0, 0.0, 0.0)
    a = previous[0]
    if len(previous) == 1:
        return (1.0 + 0.5 * h / a, -0.5 * h / a, 0.0)
    b = previous[1]
    return (1.0 + h * (2.0 * h + 3.0 * (2.0 * a + b)) / (6.0 * a * (a + b)),
            -h * (2.0 * h + 3.0 * (a + b)) / (6.0 * a * b),
            h * (2.0 * h + 3.0 * a) / (6.0 * b * (a + b)))


class Integrator:
    """Launches the kernels of one step on ``markers`` binned by ``cells``, with ``bodies`` if any;
    the launches a scheme shares (subclasses: MidpointIntegrator, AdamsBashforthIntegrator).

    active: per replica, 1 while it runs, 0 once it failed (its markers and bodies then stay put);
    driving: each replica's driving acceleration, set at the start of every step (solver.driving);
    capture: replay each step from a captured graph (CUDA devices only; module docstring).
    conserve_volume: after each density re-initialisation, restore every replica's fluid volume
    sum m / rho to its initial value (FluidConfig.conserve_volume, kernels.volume).
    time_step: the step's dt on the device [s], set by ``step``;
    weights: the step's weights on the rates of this step and the two before, on the device [1]
    ((1, 0, 0) but under Adams-Bashforth; the held flow rate's drive needs them, kernels.driving).
    """

    #: The scheme's name in TimeConfig.integrator.
    scheme = ""
    #: Whether the scheme needs the markers' start-of-step state (DeviceMarkers x0, v0, rho0).
    needs_start_state = False

    def __init__(self, markers: DeviceMarkers, cells: CellList, params: sph.SPHParams, walls, device,
                 active: wp.array, driving: Driving, bodies: BodySystem | None = None, capture: bool = False,
                 conserve_volume: bool = False):
        self.m = markers
        self.driving = driving
        self.active = active
        self.cells = cells
        self.params = params
        self.walls = walls
        self.device = device
        self.bodies = bodies
        self.body_geometry = bodies.geometry if bodies else empty_body_geometry(device)
        if capture and not wp.get_device(device).is_cuda:
            raise ValueError(f"capture_steps: steps are captured on CUDA devices only, not on {device} "
                             f"(Warp's CPU capture misplaces strided views; solver.integrator)")
        self.capture = capture
        self.fluid_volume = self._fluid_volumes(active.shape[0]) if conserve_volume else None
        self._volume_sums = reduction.SlotSums(active.shape[0], 1, device) if conserve_volume else None
        self.time_step = wp.zeros(1, dtype=float, device=device)
        self.weights = wp.array([1.0, 0.0, 0.0], dtype=float, device=device)
        self._time_step_value: float | None = None
        self._graphs: dict[bool, object] = {}
        self._launched: set[bool] = set()
        #: The scheme's own device state that the next step reads, by checkpoint name, and the
        #: per-marker part of it, which follows the markers when they are sorted.
        self.history: dict[str, wp.array] = {}
        self.sorted_history: list[wp.array] = []

    def _fluid_volumes(self, replicas: int) -> wp.array:
        """Each replica's initial fluid volume sum m / rho [m^3], from the markers as they start."""
        fluid = self.m.kind.numpy() == sph.FLUID
        volumes = np.bincount(self.m.replica.numpy()[fluid], minlength=replicas,
                              weights=self.m.mass.numpy()[fluid].astype(np.float64) / self.m.rho.numpy()[fluid])
        return wp.array(volumes, dtype=wp.float64, device=self.device)

    def _launch(self, kernel, inputs):
        wp.launch(kernel, dim=self.m.count, inputs=inputs, device=self.device)

    def _boundary_conditions(self) -> None:
        m, g, p = self.m, self.cells.grid, self.params
        self._launch(sph.equation_of_state, [m.kind, m.rho, p, m.pressure, m.pressure_over_rho2])
        self._launch(sph.extrapolate_boundary, [g, m.position_mass, m.replica, m.rho, m.kind, m.boundary_accel, p,
                                                self.driving.body_force, m.pressure, m.rho, m.pressure_over_rho2])

    def evaluate_rates(self) -> None:
        """drho/dt, dv/dt and the XSPH transport velocity of the current state."""
        m, g, p = self.m, self.cells.grid, self.params
        self._boundary_conditions()
        self._launch(sph.xsph_correction, [g, m.position_mass, m.replica, m.velocity_density, m.kind, p,
                                           m.transport_velocity])
        self._launch(sph.fluid_rates, [g, m.position_mass, m.replica, m.velocity_density, m.transport_pressure, m.kind,
                                       m.marker_id, m.surface_normal, m.surface_depth, m.boundary_omega,
                                       self.walls, self.body_geometry, p, self.driving.body_force, m.drho_dt, m.dv_dt])

    def reinitialise_density(self) -> None:
        """Density of the fluid from the Shepard-normalised summation (Eq. 9), scaled to the fluid's
        initial volume with conserve_volume."""
        m, g, p = self.m, self.cells.grid, self.params
        self._boundary_conditions()
        rho_new = m.scratch[wp.float32]
        self._launch(sph.shepard_density, [g, m.position_mass, m.replica, m.velocity_density, m.kind, p, rho_new])
        wp.copy(m.rho, rho_new)
        if self.fluid_volume is not None:
            self._volume_sums.reset()
            self._launch(volume.add_fluid_volume, [m.kind, m.replica, m.mass, m.rho, self._volume_sums.partial])
            self._launch(volume.restore_fluid_volume, [m.kind, m.replica, self.active, self._volume_sums.total(),
                                                       self.fluid_volume, m.rho])

    def sort(self, also=()) -> None:
        """Wraps the positions into the box, re-bins the markers and reorders every marker array
        (the scheme's per-marker history included, and the per-marker arrays ``also``) by cell."""
        self.m.reorder(self.cells.build(self.m.x, self.m.replica), also=self.sorted_history + list(also))

    def set_time_step(self, dt: float) -> None:
        """Makes dt [s] the device's time step (copied only when it changes)."""
        if dt != self._time_step_value:
            self.time_step.assign(np.array([dt], dtype=np.float32))
            self._time_step_value = dt

    def step(self, dt: float, reinitialise: bool) -> None:
        """Advances fluid and bodies by dt [s]; re-initialises the density first when asked.

        With capture, the first step of each kind is launched (it compiles and loads what the
        step needs, which a capture may not do), the second captured, and the rest replayed.
        """
        self.set_time_step(dt)
        graph = self._graphs.get(reinitialise)
        if graph is not None:
            wp.capture_launch(graph)
        elif self.capture and reinitialise in self._launched:
            with wp.ScopedCapture(device=self.device) as captured:
                self._launch_step(reinitialise)
            self._graphs[reinitialise] = captured.graph
            wp.capture_launch(captured.graph)
        else:
            self._launch_step(reinitialise)
            self._launched.add(reinitialise)
        if self.bodies:
            self.bodies.impulse_time += dt

    def _launch_step(self, reinitialise: bool) -> None:
        """The launches of one step of time_step[0]: nothing here may depend on the host's state
        beyond ``reinitialise``, since a captured graph replays them as they were launched."""
        raise NotImplementedError

    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        """Host copies of ``history`` (none for a one-step scheme)."""
        return {name: a.numpy() for name, a in self.history.items()}

    def checkpoint_meta(self) -> dict:
        """The scheme's own host state, JSON-able."""
        return {}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        """Takes back what ``checkpoint_arrays`` and ``checkpoint_meta`` returned."""
        for name, a in self.history.items():
            a.assign(arrays[name])


class MidpointIntegrator(Integrator):
    """The explicit midpoint rule (module docstring): two rate evaluations a step."""

    scheme = "midpoint"
    needs_start_state = True

    def advance_stage(self, fraction: float, last_stage: bool) -> None:
        """The fluid's state ``fraction`` of the time step on from the step's start with the current
        rates; positions wrapped into the box on the ``last_stage`` only (kernels.neighbours says why)."""
        m = self.m
        self._launch(sph.advance_fluid, [self.cells.grid, m.kind, m.replica, self.active, m.x0, m.v0, m.rho0, m.transport_velocity,
                                         m.dv_dt, m.drho_dt, self.time_step, fraction, int(last_stage), m.x, m.v, m.rho])

    def _launch_step(self, reinitialise: bool) -> None:
        m, bodies = self.m, self.bodies
        self.sort()  # BCE markers binned where the last stage placed them, half a step behind
        self.driving.update(m, bodies, self.time_step, self.weights, self.active)
        if bodies:
            bodies.place_markers(m, self.cells.grid)
        if reinitialise:
            self.reinitialise_density()
        wp.copy(m.x0, m.x)
        wp.copy(m.v0, m.v)
        wp.copy(m.rho0, m.rho)
        if bodies:
            bodies.save_start()
        for fraction in (0.5, 1.0):
            if bodies and fraction == 1.0:
                bodies.place_markers(m, self.cells.grid)
            self.evaluate_rates()
            if bodies:
                bodies.compute_loads(m, self.cells.grid, self.params)
                bodies.advance(self.time_step, fraction, self.active)
            self.advance_stage(fraction, last_stage=fraction == 1.0)
        if bodies:
            bodies.accumulate_impulse(self.time_step)


class AdamsBashforthIntegrator(Integrator):
    """Third-order Adams-Bashforth for velocities, densities and the bodies' motion (module
    docstring): one rate evaluation a step. The fluid's rates of the two steps before live in
    dv_dt_1, dv_dt_2, drho_dt_1, drho_dt_2 (sorted with the markers), the bodies' in
    ``body_history``; ``previous_steps`` are those steps' lengths [s], latest first (fewer at the
    start and after a step of another length), and ``weights`` the current step's weights on the device.
    """

    scheme = "adams_bashforth3"

    def __init__(self, markers: DeviceMarkers, *args, **kwargs):
        super().__init__(markers, *args, **kwargs)
        n = markers.count
        self.dv_dt_1 = wp.zeros(n, dtype=wp.vec3, device=self.device)
        self.dv_dt_2 = wp.zeros(n, dtype=wp.vec3, device=self.device)
        self.drho_dt_1 = wp.zeros(n, dtype=float, device=self.device)
        self.drho_dt_2 = wp.zeros(n, dtype=float, device=self.device)
        self.body_history = self.bodies.multistep_history() if self.bodies else {}
        fluid = {name: getattr(self, name) for name in ("dv_dt_1", "dv_dt_2", "drho_dt_1", "drho_dt_2")}
        self.history = {**fluid, **{f"bodies.{name}": a for name, a in self.body_history.items()}}
        self.sorted_history = list(fluid.values())
        self.previous_steps: list[float] = []
        self._weights_value: tuple | None = (1.0, 0.0, 0.0)

    def step(self, dt: float, reinitialise: bool) -> None:
        previous = self.previous_steps
        if previous and not 1.0 / MAX_STEP_RATIO <= dt / previous[0] <= MAX_STEP_RATIO:
            previous = []
        weights = adams_bashforth_weights(dt, previous)
        if weights != self._weights_value:
            self.weights.assign(np.array(weights, dtype=np.float32))
            self._weights_value = weights
        super().step(dt, reinitialise)
        self.previous_steps = [dt] + previous[:1]

    def _launch_step(self, reinitialise: bool) -> None:
        m, bodies = self.m, self.bodies
        self.sort()  # BCE markers binned where the last step placed them, a step behind
        self.driving.update(m, bodies, self.time_step, self.weights, self.active)
        if bodies:
            bodies.place_markers(m, self.cells.grid)
        if reinitialise:
            self.reinitialise_density()
        self.evaluate_rates()
        if bodies:
            bodies.compute_loads(m, self.cells.grid, self.params)
            bodies.advance_multistep(self.time_step, self.weights, self.body_history, self.active)
        self._launch(sph.advance_fluid_multistep, [
            self.cells.grid, m.kind, m.replica, self.active, m.transport_velocity, m.dv_dt, m.drho_dt, self.time_step,
            self.weights, self.dv_dt_1, self.dv_dt_2, self.drho_dt_1, self.drho_dt_2, m.x, m.v, m.rho])

    def checkpoint_meta(self) -> dict:
        return {"previous_steps": list(self.previous_steps)}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        super().restore(arrays, meta)
        self.previous_steps = list(meta["previous_steps"])


#: The integrator class of each TimeConfig.integrator.
SCHEMES = {cls.scheme: cls for cls in (MidpointIntegrator, AdamsBashforthIntegrator)}
