"""The step as launched: the time step on the device, captured steps (CUDA graphs), and the
Adams-Bashforth scheme's weights, history and limits."""

import dataclasses

import numpy as np
import pytest
import warp as wp

from solver import BodyConfig, BoxDomain, FluidConfig, Simulation, SimulationConfig, TimeConfig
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


def test_adams_bashforth_viscous_limit_is_below_the_viscous_number_a_run_diverged_at():
    """The scheme is stable on the negative real axis to 6/11 (the midpoint rule to 2), so its
    viscous limit is at most 3/11 as long; the acoustic limit is the same. At 3/11 exactly, nu dt /
    h^2 = 0.0341, the a = 6 dx sphere of single_sphere diverged twice on a GPU, where 0.0323 (a = 5 dx)
    ran 78 600 steps: the limit must lie below the stable run's viscous number."""
    config = sphere_in_box()
    midpoint, multistep = (step_limits(c, 1e-3, 1.0) for c in (config, adams_bashforth(config)))
    h, nu = config.smoothing_length, config.fluid.kinematic_viscosity
    assert multistep.viscous * nu / h**2 < 0.0323 < 3 / 11 * midpoint.viscous * nu / h**2
    assert multistep.viscous == pytest.approx(0.9 * 3 / 11 * midpoint.viscous, rel=1e-12)
    assert multistep.acoustic == midpoint.acoustic


def viscous_sphere_in_box(integrator: str, step_over_limit: float) -> SimulationConfig:
    """A sphere moving in a periodic box of Wendland fluid viscous enough that the scheme's viscous
    limit sets the step (c_s dt / h = 0.4 there, the acoustic limit at C = 0.6 being 1.5 times as
    long), run at ``step_over_limit`` times that limit."""
    sphere = BodyConfig.sphere(3 * DX, (6.3 * DX, 6 * DX, 6 * DX), velocity=(2e-3, 3e-4, 0.0))
    fluid = FluidConfig(reference_velocity=2e-3, kernel="wendland_c2")
    time = TimeConfig(end_time=1.0, sample_interval=1.0, integrator=integrator, courant=0.6)
    config = SimulationConfig(domain=BoxDomain(size=(12 * DX,) * 3), spacing=DX, fluid=fluid, time=time, bodies=(sphere,))
    h = config.smoothing_length
    viscous_number = step_limits(config, 0.0, 0.0).viscous * config.fluid.kinematic_viscosity / h**2
    kinematic = viscous_number * config.sound_speed * h / 0.4
    config = config.replace(fluid=dataclasses.replace(fluid, viscosity=kinematic * fluid.density))
    step = step_over_limit * step_limits(config, 0.0, 0.0).viscous
    return config.replace(time=dataclasses.replace(time, fixed_time_step=step))


@pytest.mark.parametrize("integrator", ["midpoint", "adams_bashforth3"])
def test_each_scheme_is_stable_at_its_viscous_limit_and_diverges_well_beyond_it(device, integrator):
    """The viscous limit (Morris et al. 1997's 0.125 h^2 / nu, times the scheme's real-axis
    stability and margin: solver.integrator) is a real stability bound of the SPH viscous term with
    a body in the flow, not a loose one: 300 steps at it stay bounded, while at 1.45 times it the run
    diverges within 300 steps (on this box the midpoint rule diverged from 1.12 times its limit, the
    Adams-Bashforth scheme from 1.3). The margin below the edge is what the 6 dx sphere in a pipe,
    which diverged at the unmargined 3/11, lacked."""
    from solver import SimulationDiverged

    sim = Simulation(viscous_sphere_in_box(integrator, 1.0), device=device)
    start = np.abs(sim.fluid_state()["v"]).max()
    for _ in range(300):
        sim.step()
    assert np.abs(sim.fluid_state()["v"]).max() < 2e-3 + start
    sim = Simulation(viscous_sphere_in_box(integrator, 1.45), device=device)
    with pytest.raises(SimulationDiverged):
        for _ in range(300):
            sim.step()
