"""The step as launched: the time step on the device, captured steps (CUDA graphs), and the
Adams-Bashforth scheme's weights, history and limits."""

import dataclasses

import numpy as np
import pytest
import warp as wp

from solver import (BodyConfig, BoxDomain, FluidConfig, PipeDomain, Simulation, SimulationConfig, SimulationDiverged,
                    TimeConfig)
from solver.dimensionless import body_force_for_reynolds
from solver.integrator import EVALUATIONS_PER_STEP, adams_bashforth_weights
from solver.simulation import step_limits

DX = 1e-4


def sphere_in_box(end_time=0.05):
    """A sphere moving across a periodic face of a box of fluid: the bodies' launches in the step too."""
    sphere = BodyConfig.sphere(3 * DX, (10.5 * DX, 6 * DX, 6 * DX), velocity=(2e-3, 3e-4, 0.0))
    return SimulationConfig(domain=BoxDomain(size=(12 * DX,) * 3), spacing=DX, fluid=FluidConfig(reference_velocity=2e-3),
                            time=TimeConfig(end_time=end_time, sample_interval=end_time), bodies=(sphere,))


@pytest.mark.parametrize("integrator", ["midpoint", "adams_bashforth3"])
def test_captured_steps_replay_the_uncaptured_ones_to_the_bit(device, integrator):
    """25 steps (two density re-initialisations, two adaptive time-step changes, and under
    Adams-Bashforth the weights of a history that restarts) replayed from the captured graphs equal
    the launched ones bitwise, under both schemes; off CUDA, capture is refused."""
    config = sphere_in_box().replace(time=dataclasses.replace(sphere_in_box().time, integrator=integrator))
    if not wp.get_device(device).is_cuda:
        with pytest.raises(ValueError, match="capture_steps"):
            Simulation(config, device=device, capture_steps=True)
        return
    runs = [Simulation(config, device=device, capture_steps=capture) for capture in (False, True)]
    for sim in runs:
        for _ in range(25):
            sim.step()
    assert runs[1].integrator._graphs, "the second run must have replayed captured steps"
    assert len({sim.dt for sim in runs}) == 1
    launched, replayed = (sim.markers.to_numpy() for sim in runs)
    for name in launched:
        np.testing.assert_array_equal(launched[name], replayed[name], err_msg=name)
    bodies = [sim.bodies.sample() for sim in runs]
    for name in bodies[0]:
        np.testing.assert_array_equal(bodies[0][name], bodies[1][name], err_msg=name)


def test_a_changed_time_step_moves_the_markers_by_the_new_step(device):
    """The stage reads dt from the device: after set_time_step(dt2) a whole stage moves each
    fluid marker by <v> dt2 from the step's start, not by the step set before."""
    sim = Simulation(sphere_in_box(), device=device)
    m, integrator = sim.markers, sim.integrator
    wp.copy(m.x0, m.x)
    speed = np.array([1e-3, -2e-3, 5e-4], dtype=np.float32)
    m.transport_velocity.assign(np.tile(speed, (sim.marker_count, 1)))
    start = m.x.numpy().copy()
    fluid = m.kind.numpy() == 0
    for dt in (1e-5, 3e-5):
        integrator.set_time_step(dt)
        integrator.advance_stage(1.0, last_stage=False)
        moved = m.x.numpy()[fluid] - start[fluid]
        np.testing.assert_allclose(moved, np.tile(speed * dt, (fluid.sum(), 1)), rtol=0, atol=1e-6 * DX)


def test_adams_bashforth_weights_integrate_the_quadratic_through_the_rates():
    """Constant steps give the textbook 23/12, -16/12, 5/12; unequal steps integrate a quadratic
    rate exactly over the step (three rates) and a linear one with two; none is Euler."""
    assert adams_bashforth_weights(0.1, [0.1, 0.1]) == pytest.approx((23 / 12, -16 / 12, 5 / 12), rel=1e-12)
    assert adams_bashforth_weights(0.1, [0.1]) == pytest.approx((1.5, -0.5, 0.0), rel=1e-12)
    assert adams_bashforth_weights(0.1, []) == (1.0, 0.0, 0.0)
    rate = np.poly1d([3.0, -2.0, 0.5])  # f(t) = 3 t^2 - 2 t + 0.5
    t_now, step, previous = 0.7, 0.13, [0.2, 0.05]
    times = [t_now, t_now - previous[0], t_now - previous[0] - previous[1]]
    weights = adams_bashforth_weights(step, previous)
    exact = rate.integ()(t_now + step) - rate.integ()(t_now)
    assert step * sum(w * rate(t) for w, t in zip(weights, times)) == pytest.approx(exact, rel=1e-12)
    line = np.poly1d([-1.5, 0.8])  # with one step before, a linear rate exactly
    weights = adams_bashforth_weights(step, previous[:1])
    exact = line.integ()(t_now + step) - line.integ()(t_now)
    assert step * sum(w * line(t) for w, t in zip(weights, times)) == pytest.approx(exact, rel=1e-12)


def adams_bashforth(config: SimulationConfig) -> SimulationConfig:
    return config.replace(time=dataclasses.replace(config.time, integrator="adams_bashforth3"))


def test_adams_bashforth_history_starts_afresh_after_a_step_of_another_length(device):
    """Euler, then second order, then third; a step cut to a tenth (as before a sample time)
    and the full step after it each start the history again."""
    sim = Simulation(adams_bashforth(sphere_in_box()), device=device)
    dt = sim.dt
    seen = []
    for step in (dt, dt, dt, dt / 10, dt, dt, dt):
        sim.step(step)
        seen.append(tuple(round(w, 9) for w in sim.integrator.weights.numpy().astype(float)))
    third = (round(23 / 12, 6), round(-16 / 12, 6), round(5 / 12, 6))
    assert [tuple(round(w, 6) for w in s) for s in seen] == [
        (1.0, 0.0, 0.0), (1.5, -0.5, 0.0), third, (1.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.5, -0.5, 0.0), third]
    assert EVALUATIONS_PER_STEP["adams_bashforth3"] == 1 and EVALUATIONS_PER_STEP["midpoint"] == 2
    assert sim.markers.x0 is None, "a one-step scheme keeps no start state"


def test_adams_bashforth_viscous_limit_is_seven_tenths_of_three_elevenths_of_the_midpoint_rules():
    """The scheme is stable on the negative real axis to 6/11 (the midpoint rule to 2), so its
    viscous limit is at most 3/11 as long; free spheres a few spacings across need 0.7 of that
    (test_adams_bashforth_free_sphere_in_a_pipe_is_stable_at_its_viscous_limit); the acoustic
    limit is the same."""
    config = sphere_in_box()
    midpoint, multistep = (step_limits(c, 1e-3, 1.0) for c in (config, adams_bashforth(config)))
    assert multistep.viscous == pytest.approx(0.7 * 3 / 11 * midpoint.viscous, rel=1e-12)
    assert multistep.acoustic == midpoint.acoustic


def fastest_fluid_after(config: SimulationConfig, steps: int, device) -> float:
    """max |v| of the fluid after ``steps`` steps of ``config`` [m/s]; SimulationDiverged if it diverges first."""
    sim = Simulation(config, device=device)
    for _ in range(steps):
        sim.step()
    return float(np.abs(sim.fluid_state()["v"]).max())


def viscous_sphere_in_box(step_over_limit: float) -> SimulationConfig:
    """A sphere moving in a periodic box of Wendland fluid viscous enough that the midpoint rule's
    viscous limit sets the step (c_s dt / h = 0.4 there, the acoustic limit at C = 0.6 being 1.5
    times as long), run at ``step_over_limit`` times that limit."""
    sphere = BodyConfig.sphere(3 * DX, (6.3 * DX, 6 * DX, 6 * DX), velocity=(2e-3, 3e-4, 0.0))
    fluid = FluidConfig(reference_velocity=2e-3, kernel="wendland_c2")
    time = TimeConfig(end_time=1.0, sample_interval=1.0, courant=0.6)
    config = SimulationConfig(domain=BoxDomain(size=(12 * DX,) * 3), spacing=DX, fluid=fluid, time=time, bodies=(sphere,))
    h = config.smoothing_length
    kinematic = config.time.viscous_number * config.sound_speed * h / 0.4
    config = config.replace(fluid=dataclasses.replace(fluid, viscosity=kinematic * fluid.density))
    step = step_over_limit * step_limits(config, 0.0, 0.0).viscous
    return config.replace(time=dataclasses.replace(time, fixed_time_step=step))


def test_the_midpoint_rule_is_stable_at_its_viscous_limit_and_diverges_well_beyond_it(device):
    """The viscous limit, Morris et al. 1997's 0.125 h^2 / nu, is a real stability bound of the SPH
    viscous term with a body in the flow, not a loose one: 300 steps at it stay bounded, while at
    1.45 times it the run diverges within 300 steps (on this box from 1.12 times it)."""
    assert fastest_fluid_after(viscous_sphere_in_box(1.0), 300, device) < 2e-3
    with pytest.raises(SimulationDiverged):
        fastest_fluid_after(viscous_sphere_in_box(1.45), 300, device)


def free_sphere_in_pipe(step_over_limit: float) -> SimulationConfig:
    """A free sphere of a = 2 dx released at r/R = 0.68 into the developed flow of a pipe of R = 10 dx
    at Re = 10 (a/R = 0.2, a period of 8 a), Wendland C2, the Adams-Bashforth scheme at C = 0.6: nu /
    (c_s h) is 1/14, as for the a = 6 dx sphere of single_sphere at Re = 60, so the viscous limit
    (c_s dt / h = 0.33 there) sets the step; run at ``step_over_limit`` times that limit."""
    radius = 10 * DX
    domain = PipeDomain(radius=radius, length=16 * DX)
    fluid = FluidConfig(density=1000.0, viscosity=1e-2, kernel="wendland_c2")
    sphere = BodyConfig.sphere(2 * DX, (12.25 * DX, 5.45 * DX, -4.06 * DX))  # r = 0.68 R, off the lattice's diagonals
    time = TimeConfig(end_time=1.0, sample_interval=1.0, integrator="adams_bashforth3", courant=0.6)
    config = SimulationConfig(domain=domain, spacing=DX, fluid=fluid, time=time, bodies=(sphere,),
                              body_force=body_force_for_reynolds(domain, fluid, 10.0), initial_velocity="steady")
    step = step_over_limit * step_limits(config, config.reference_velocity, 0.0).viscous
    return config.replace(time=dataclasses.replace(time, fixed_time_step=step))


def test_adams_bashforth_free_sphere_in_a_pipe_is_stable_at_its_viscous_limit():
    """The free sphere of free_sphere_in_pipe stays bounded for 600 steps at the scheme's viscous
    limit (0.7 of 3/11 of the midpoint rule's, nu dt / h^2 = 0.0239), and diverges within 600 steps at
    1.15 times it (0.0275, 0.81 of 3/11: on this pipe it diverged from between 0.72 and 0.81). The
    sphere's rotation is what needs the margin: held at zero, or with no sphere, it ran at 3/11
    (solver.integrator). CPU only: the bound is the scheme's, not the device's."""
    config = free_sphere_in_pipe(1.0)
    h = config.smoothing_length
    assert config.time.fixed_time_step * config.fluid.kinematic_viscosity / h**2 == pytest.approx(0.7 * 3 / 11 * 0.125)
    assert config.time.fixed_time_step < step_limits(config, config.reference_velocity, 0.0).acoustic
    assert fastest_fluid_after(config, 600, "cpu") < 2.0 * config.reference_velocity
    with pytest.raises(SimulationDiverged):
        fastest_fluid_after(free_sphere_in_pipe(1.15), 600, "cpu")
