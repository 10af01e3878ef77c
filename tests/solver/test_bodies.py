"""Rigid bodies: Newton-Euler with Euler parameters, momentum exchange with the fluid, lubrication."""

import dataclasses

import numpy as np
import pytest
import warp as wp

from solver import BodyConfig, BoxDomain, ChannelDomain, FluidConfig, PipeDomain, Simulation, SimulationConfig, TimeConfig
from solver import shapes
from solver.dimensionless import convective_time, laminar_mean_velocity
from solver.kernels import lubrication as lk

DX = 1e-4


def box(bodies, size=12, end_time=0.05, **changes):
    return SimulationConfig(domain=BoxDomain(size=(size * DX,) * 3), spacing=DX,
                            fluid=FluidConfig(reference_velocity=1e-3),
                            time=TimeConfig(end_time=end_time, sample_interval=end_time), bodies=tuple(bodies), **changes)


#: Both time integrators (solver.integrator): the tests of behaviour every scheme must keep run with each.
INTEGRATORS = pytest.mark.parametrize("integrator", ["midpoint", "adams_bashforth3"])


def scheme(config: SimulationConfig, integrator: str) -> SimulationConfig:
    return config.replace(time=dataclasses.replace(config.time, integrator=integrator))


@INTEGRATORS
def test_torque_free_body_conserves_energy_and_angular_momentum(device, integrator):
    """Eqs. 14-17 with no load under each scheme's body kernels (the midpoint rule's two stages, the
    Adams-Bashforth step of one evaluation), principal moments (1, 2, 3) x J0 and a generic spin:
    kinetic energy and world angular momentum kept to 1e-4 over 5000 steps, q a unit quaternion."""
    from solver.integrator import adams_bashforth_weights

    body = BodyConfig(shape="ellipsoid", radii=(2 * DX, 3 * DX, 4 * DX), position=(6 * DX,) * 3,
                      velocity=(0.0, 0.0, 0.0), angular_velocity=(30.0, 2.0, 40.0))
    sim = Simulation(scheme(box([body]), integrator), device=device)
    b, steps = sim.bodies, sim.integrator
    inertia = np.array([1.0, 2.0, 3.0]) * b.inertia.numpy()[0].min()
    b.inertia.assign(inertia[None, :].astype(np.float32))
    b.omega.assign(np.array([[30.0, 2.0, 40.0]], dtype=np.float32))

    def invariants():
        q, w = b.orientation.numpy()[0].astype(float), b.omega.numpy()[0].astype(float)
        return 0.5 * w @ (inertia * w), shapes.rotation_matrix(q) @ (inertia * w)

    e0, l0 = invariants()
    q_start = b.orientation.numpy()[0].copy()
    dt = 2e-4
    steps.set_time_step(dt)
    for k in range(5000):  # t = 1 s, |w| = 50 rad/s: about 8 turns of the spin
        if integrator == "midpoint":
            b.save_start()
            b.advance(steps.time_step, 0.5, sim.active)
            b.advance(steps.time_step, 1.0, sim.active)
        else:
            steps.weights.assign(np.array(adams_bashforth_weights(dt, [dt] * min(k, 2)), dtype=np.float32))
            b.advance_multistep(steps.time_step, steps.weights, steps.body_history, sim.active)
    e1, l1 = invariants()
    assert e1 == pytest.approx(e0, rel=1e-4)
    np.testing.assert_allclose(l1, l0, rtol=0, atol=1e-4 * np.linalg.norm(l0))
    assert np.linalg.norm(b.orientation.numpy()[0]) == pytest.approx(1.0, abs=1e-6)
    assert np.abs(b.orientation.numpy()[0] - q_start).max() > 0.1, "the body must have turned"


def _momenta(sim) -> tuple[np.ndarray, np.ndarray]:
    """Momentum of the fluid and of the run's one body [kg m/s]."""
    s = sim.state()
    fluid = s["kind"] == 0
    return (np.sum(s["mass"][fluid, None] * s["v"][fluid].astype(float), axis=0),
            sim.bodies.masses[0] * sim.bodies.sample()["velocity"][0])


@INTEGRATORS
def test_fluid_and_body_exchange_momentum_exactly(device, integrator):
    """Periodic box, no walls, no body force: a moving sphere hands its momentum to the fluid, and
    the total (fluid plus body) stays what it was to float32 round-off."""
    sim = Simulation(scheme(box([BodyConfig.sphere(3 * DX, (6 * DX,) * 3, velocity=(1e-3, 2e-4, 0.0))]), integrator), device=device)
    fluid0, body0 = _momenta(sim)
    for _ in range(30):
        sim.step()
    fluid1, body1 = _momenta(sim)
    assert np.linalg.norm(body1) < 0.5 * np.linalg.norm(body0), "the body must have slowed down"
    np.testing.assert_allclose(fluid1 + body1, fluid0 + body0, rtol=0, atol=1e-6 * np.linalg.norm(body0))


@INTEGRATORS
def test_momentum_exchange_stays_exact_while_the_body_crosses_a_periodic_face(device, integrator):
    """Fluid streaming at U = 2 mm/s along x through the periodic box, a sphere at 1.25 U whose
    centre crosses the x face after a few steps (under 0.1 dx a step): every pair force still acts on
    both of its markers, so the total momentum stays what it was to float32 round-off while BCE
    and fluid markers cross the face between binnings."""
    u = 2e-3
    sphere = BodyConfig.sphere(3 * DX, (11.7 * DX, 6 * DX, 6 * DX), velocity=(1.25 * u, 0.0, 0.0))
    sim = Simulation(scheme(box([sphere]), integrator), device=device)
    v = np.zeros((sim.fluid_count, 3))
    v[:, 0] = u
    sim.set_fluid_velocities(v)
    start = sum(_momenta(sim))
    relative = sim.bodies.masses[0] * 0.25 * u
    while sim.time < 1.6 * DX / (1.25 * u):  # 26 steps of the midpoint rule, 96 of the viscous-limited multistep
        sim.step()
    assert sim.bodies.sample()["position"][0, 0] > 13 * DX, "the centre must have crossed the face"
    np.testing.assert_allclose(sum(_momenta(sim)), start, rtol=0, atol=1e-5 * relative)


@INTEGRATORS
def test_mean_force_is_the_impulse_that_changed_the_momentum(device, integrator):
    """body_mean_force over each sample interval is the impulse of the loads that advanced the
    body: M (V_k - V_k-1) = mean F_k (t_k - t_k-1) for a free sphere slowing down in fluid at rest,
    to float32 round-off, while the last stage's force alone does not give it. With the
    Adams-Bashforth scheme the impulse is that of its weighted loads."""
    sphere = BodyConfig.sphere(3 * DX, (6 * DX,) * 3, velocity=(1e-3, 2e-4, 0.0))
    config = box([sphere]).replace(time=TimeConfig(end_time=0.12, sample_interval=0.03, integrator=integrator))
    sim = Simulation(config, device=device)
    ds = sim.run()
    assert ds.step.values[1] > 5, "several steps to a sample interval"
    momentum_change = sim.bodies.masses[0] * np.diff(ds.body_velocity.values[:, 0], axis=0)
    impulse = ds.body_mean_force.values[1:, 0] * np.diff(ds.time.values)[:, None]
    scale = np.abs(momentum_change).max()
    np.testing.assert_allclose(impulse, momentum_change, rtol=0, atol=1e-4 * scale)
    last_stage = ds.body_force.values[1:, 0] * np.diff(ds.time.values)[:, None]
    assert np.abs(last_stage - momentum_change).max() > 1e-2 * scale


@INTEGRATORS
def test_neutrally_buoyant_sphere_at_rest_stays_put(device, integrator):
    sim = Simulation(scheme(box([BodyConfig.sphere(3 * DX, (6 * DX,) * 3)], end_time=0.1), integrator), device=device)
    ds = sim.run()
    drift = np.linalg.norm(ds.body_position.values[-1, 0] - ds.body_position.values[0, 0])
    assert drift < 1e-4 * DX
    assert np.abs(ds.body_velocity.values).max() < 1e-8


@INTEGRATORS
def test_body_crosses_the_periodic_boundary_and_travel_is_unwrapped(device, integrator):
    """Fluid and sphere in uniform motion at U along x: after 1.25 box lengths the unwrapped travel
    is U t, while the stored centre stays in the box."""
    u = 3e-3  # Mach 0.3 against c_s = 10 mm/s: fewer steps per box length
    config = box([BodyConfig.sphere(3 * DX, (6 * DX,) * 3, velocity=(u, 0.0, 0.0))], end_time=0.5)
    sim = Simulation(scheme(config, integrator), device=device)
    v = np.zeros((sim.fluid_count, 3))
    v[:, 0] = u
    sim.set_fluid_velocities(v)
    ds = sim.run()
    assert ds.body_travel.values[-1, 0] == pytest.approx(u * 0.5, rel=1e-3)
    assert ds.body_position.values[-1, 0, 0] == pytest.approx(6 * DX + u * 0.5, rel=1e-3)
    assert 0 <= sim.bodies.position.numpy()[0, 0] < 12 * DX


def _lubrication_forces(config, device):
    sim = Simulation(config, device=device)
    b = sim.bodies
    wp.launch(lk.sphere_lubrication, dim=b.count, device=sim.device,
              inputs=[sim.cells.grid, b.walls, b.replica, b.shape, b.radii, b.position, b.velocity, b.count,
                      config.lubrication_range, config.fluid.viscosity, b.lub_force])
    return b.lub_force.numpy().astype(float)


def test_sphere_sphere_lubrication_is_eq18(device):
    """Two spheres (radii 3 dx and 4 dx) 0.3 dx apart closing at 1 mm/s, cut-off 0.5 dx:
    F = -6 pi mu (a1 a2 / (a1 + a2))^2 (1/s - 1/Delta_c) v_n, equal and opposite."""
    a1, a2, gap, cutoff = 3 * DX, 4 * DX, 0.3 * DX, 0.5 * DX
    config = box([BodyConfig.sphere(a1, (5 * DX, 8 * DX, 8 * DX), velocity=(1e-3, 0, 0)),
                  BodyConfig.sphere(a2, (5 * DX + a1 + a2 + gap, 8 * DX, 8 * DX), velocity=(0, 0, 0))],
                 size=18, lubrication_cutoff=cutoff)
    f = _lubrication_forces(config, device)
    mu = config.fluid.viscosity
    expected = -6 * np.pi * mu * (a1 * a2 / (a1 + a2)) ** 2 * (1 / gap - 1 / cutoff) * 1e-3
    assert f[0, 0] == pytest.approx(expected, rel=1e-4)
    assert f[1, 0] == pytest.approx(-expected, rel=1e-4)
    assert np.abs(f[:, 1:]).max() < 1e-6 * abs(expected)


def test_lubrication_vanishes_beyond_the_cutoff_and_for_tangential_motion(device):
    a, cutoff = 3 * DX, 0.5 * DX
    apart = box([BodyConfig.sphere(a, (5 * DX, 8 * DX, 8 * DX), velocity=(1e-3, 0, 0)),
                 BodyConfig.sphere(a, (5 * DX + 2 * a + 0.6 * DX, 8 * DX, 8 * DX))], size=18, lubrication_cutoff=cutoff)
    assert np.abs(_lubrication_forces(apart, device)).max() == 0
    sliding = box([BodyConfig.sphere(a, (5 * DX, 8 * DX, 8 * DX), velocity=(0, 1e-3, 0)),
                   BodyConfig.sphere(a, (5 * DX + 2 * a + 0.2 * DX, 8 * DX, 8 * DX))], size=18, lubrication_cutoff=cutoff)
    assert np.abs(_lubrication_forces(sliding, device)).max() < 1e-12


@pytest.mark.parametrize("domain_kind", ["channel", "pipe"])
def test_sphere_wall_lubrication_is_eq18_with_an_infinite_wall_radius(domain_kind, device):
    """A sphere 0.2 dx from the wall moving toward it at 1 mm/s: F = -6 pi mu a^2 (1/s - 1/Delta_c) v_n."""
    a, gap, cutoff = 3 * DX, 0.2 * DX, 0.5 * DX
    if domain_kind == "channel":
        domain = ChannelDomain(width=20 * DX, length=12 * DX, depth=12 * DX)
        centre, towards = (6 * DX, a + gap, 6 * DX), np.array([0, -1.0, 0])
    else:
        domain = PipeDomain(radius=10 * DX, length=12 * DX)
        centre, towards = (6 * DX, 0.0, 10 * DX - a - gap), np.array([0, 0, 1.0])
    config = SimulationConfig(domain=domain, spacing=DX, body_force=(5e-3, 0, 0),
                              time=TimeConfig(end_time=0.1, sample_interval=0.1), lubrication_cutoff=cutoff,
                              bodies=(BodyConfig.sphere(a, centre, velocity=tuple(1e-3 * towards)),))
    f = _lubrication_forces(config, device)[0]
    magnitude = 6 * np.pi * config.fluid.viscosity * a * a * (1 / gap - 1 / cutoff) * 1e-3
    np.testing.assert_allclose(f, -magnitude * towards, rtol=1e-4, atol=1e-6 * magnitude)


def _marker_lubrication(config, device):
    """Eq. 19's force on each BCE marker alone (marker_lubrication on zeroed forces), in marker order."""
    sim = Simulation(config, device=device)
    b, m = sim.bodies, sim.markers
    sim.integrator.sort()  # the grid is first built by a step or sample
    b.place_markers(m, sim.cells.grid)
    b.bce_force.zero_()
    wp.launch(lk.marker_lubrication, dim=m.count, device=sim.device,
              inputs=[sim.cells.grid, m.x, m.replica, m.v, m.kind, m.marker_id, b.first_bce, b.bce_body, b.shape,
                      m.surface_depth, config.smoothing_length, config.kernel_support, config.lubrication_range,
                      config.fluid.viscosity, b.bce_force])
    return sim, b.bce_force.numpy().astype(float)


def test_marker_wise_lubrication_is_eq19_summed_over_the_pairs_within_the_support(device):
    """An ellipsoid (radii 4, 2, 3 dx) 0.3 dx above a channel wall, approaching it at 1 mm/s: each BCE
    marker's force is sum_k -(3/2) pi mu h^2 (1/s* - 1/Delta_c) (v_ij . n) n over the wall markers
    within the kernel support whose surface gap s* = |x_ij| - d_i - d_j is below Delta_c, evaluated
    here pair by pair; in all it pushes the body off the wall."""
    a, gap = (4 * DX, 2 * DX, 3 * DX), 0.3 * DX
    body = BodyConfig(shape="ellipsoid", radii=a, position=(6 * DX, a[1] + gap, 6 * DX), velocity=(0.0, -1e-3, 0.0))
    config = SimulationConfig(domain=ChannelDomain(width=20 * DX, length=12 * DX, depth=12 * DX), spacing=DX,
                              body_force=(5e-3, 0, 0), time=TimeConfig(end_time=0.1, sample_interval=0.1),
                              bodies=(body,))
    sim, found = _marker_lubrication(config, device)
    state = sim.markers.to_numpy()
    x, v, depth, kind = (state[k].astype(float) for k in ("x", "v", "surface_depth", "kind"))
    bce, wall = np.flatnonzero(kind == 2), np.flatnonzero(kind == 1)
    xij = x[bce][:, None, :] - x[wall][None, :, :]
    for axis in (0, 2):  # the channel's periodic length and depth, 12 dx each: the nearest image
        xij[..., axis] -= 12 * DX * np.round(xij[..., axis] / (12 * DX))
    dist = np.linalg.norm(xij, axis=2)
    s = dist - depth[bce][:, None] - depth[wall][None, :]
    cutoff, h, mu = config.lubrication_range, config.smoothing_length, config.fluid.viscosity
    pairs = (s < cutoff) & (dist < config.kernel_support)
    n = xij / dist[..., None]
    vn = np.einsum("ijk,ijk->ij", v[bce][:, None, :] - v[wall][None, :, :], n)
    magnitude = 1.5 * np.pi * mu * h * h * (1 / np.maximum(s, 0.01 * cutoff) - 1 / cutoff) * vn
    expected = -np.sum(np.where(pairs[..., None], n * magnitude[..., None], 0.0), axis=1)
    assert pairs.sum() > 50
    first = sim.bodies.first_bce
    scale = np.abs(expected).max()
    np.testing.assert_allclose(found[bce - first], expected, rtol=1e-4, atol=1e-5 * scale)
    assert expected[:, 1].sum() > 0


def test_spheres_and_walls_take_no_marker_wise_lubrication_and_skip_its_pass(device):
    """Two spheres 0.2 dx apart, one 0.2 dx off the wall, closing: Eq. 19 has no pair among them
    (Eq. 18 serves spheres), so their BodySystem does not launch it; an ellipsoid's does."""
    a = 3 * DX
    spheres = (BodyConfig.sphere(a, (5 * DX, a + 0.2 * DX, 6 * DX), velocity=(1e-3, -1e-3, 0.0)),
               BodyConfig.sphere(a, (5 * DX + 2 * a + 0.2 * DX, a + 0.2 * DX, 6 * DX)))
    config = SimulationConfig(domain=ChannelDomain(width=20 * DX, length=18 * DX, depth=12 * DX), spacing=DX,
                              body_force=(5e-3, 0, 0), time=TimeConfig(end_time=0.1, sample_interval=0.1),
                              bodies=spheres)
    sim, found = _marker_lubrication(config, device)
    assert not sim.bodies.marker_lubrication
    assert np.all(found == 0.0)
    ellipsoid = BodyConfig(shape="ellipsoid", radii=(4 * DX, 2 * DX, 3 * DX), position=(9 * DX, 14 * DX, 6 * DX))
    assert Simulation(config.replace(bodies=spheres + (ellipsoid,)), device=device).bodies.marker_lubrication


def _couette(body, **changes):
    """Channel of 20 dx, walls sliding at -U and +U (shear rate 2U/w, centre at rest), steady start."""
    width = 20 * DX
    return SimulationConfig(
        domain=ChannelDomain(width=width, length=12 * DX, depth=12 * DX, bottom_wall_velocity=-1e-3, top_wall_velocity=1e-3),
        spacing=DX, initial_velocity="steady", time=TimeConfig(end_time=0.05, sample_interval=0.05),
        bodies=(body,), **changes)


@INTEGRATORS
def test_free_sphere_in_shear_spins_up_to_half_the_vorticity(device, integrator):
    """A torque-free sphere in simple shear rotates at half the vorticity, -gamma/2 about z (Stokes;
    Mikulencak & Morris 2004 for the small finite-Re correction). Released without rotation at the
    channel centre, it spins up within 10% of -gamma/2 after about 8 spin-up times rho a^2 / 15 mu
    (measured: 1.05 gamma/2 with a/w = 0.15 here). Without the rotational-traction term of
    kernels.bodies.sum_body_loads it spins at about 1.5 gamma/2."""
    config = _couette(BodyConfig.sphere(3 * DX, (6 * DX, 10 * DX, 6 * DX), angular_velocity=(0.0, 0.0, 0.0)))
    ds = Simulation(scheme(config, integrator), device=device).run()
    shear = 2e-3 / (20 * DX)
    omega = ds.body_angular_velocity.values[-1, 0]
    assert omega[2] == pytest.approx(-0.5 * shear, rel=0.10)
    assert np.abs(omega[:2]).max() < 0.05 * 0.5 * shear


@INTEGRATORS
def test_rotation_suppressed_sphere_does_not_rotate(device, integrator):
    config = _couette(BodyConfig.sphere(3 * DX, (6 * DX, 10 * DX, 6 * DX), motion="no_rotation"))
    ds = Simulation(scheme(config, integrator), device=device).run()
    assert np.all(ds.body_angular_velocity.values == 0)
    assert np.all(ds.body_quaternion.values[..., 3] == 1)
    assert np.abs(ds.body_torque.values[-1, 0, 2]) > 0, "the fluid exerts a torque that is not allowed to act"


@INTEGRATORS
def test_fixed_sphere_stays_and_reports_the_drag(device, integrator):
    """A fixed sphere on the axis of a pipe flow stays where it is and feels a drag along the flow."""
    config = SimulationConfig(domain=PipeDomain(radius=10 * DX, length=12 * DX), spacing=DX, body_force=(1e-2, 0, 0),
                              initial_velocity="steady", time=TimeConfig(end_time=0.02, sample_interval=0.02),
                              bodies=(BodyConfig.sphere(3 * DX, (6 * DX, 0.0, 0.0), motion="fixed"),))
    ds = Simulation(scheme(config, integrator), device=device).run()
    assert np.all(ds.body_position.values[-1] == ds.body_position.values[0])
    assert np.all(ds.body_velocity.values == 0)
    fx, fy, fz = ds.body_force.values[-1, 0]
    assert fx > 0 and abs(fy) < 0.05 * fx and abs(fz) < 0.05 * fx


def test_cylinder_in_plane_poiseuille_drifts_towards_its_equilibrium(device):
    """A neutrally buoyant cylinder (a/w = 0.125) released at y/w = 0.4 in steady plane Poiseuille
    flow (Re_c = rho V a / mu = 12.7) drifts towards the wall, towards y/w = 0.27 (paper Table 2),
    not back to the centre. 16 markers across, 200 steps (t* = t V / w = 0.27)."""
    from solver.validation import minimal_periodic_extent

    width, a = 1e-3, 1e-3 / 8
    dx = width / 16
    nu = 1e-6
    v_mean = 12.7 * nu / a
    config = SimulationConfig(
        domain=ChannelDomain(width=width, length=2 * width, depth=minimal_periodic_extent(dx, 1.4)),
        spacing=dx, body_force=(12 * nu * v_mean / width**2, 0, 0), initial_velocity="steady",
        time=TimeConfig(end_time=1.0, sample_interval=1.0),
        bodies=(BodyConfig.cylinder(a, (width, 0.4 * width, 0.0)),))
    sim = Simulation(config, device=device)
    ys = []
    for k in range(200):
        sim.step()
        if k % 50 == 49:
            ys.append(sim.bodies.sample()["position"][0, 1] / width)
    assert ys[-1] < 0.4 - 5e-4, ys
    assert ys[-1] < ys[1], "the drift keeps its direction"
    assert sim.bodies.sample()["velocity"][0, 1] < 0


def _held_cylinder(motion, y_over_w=0.4):
    """The cylinder of the drift test above, held at ``y_over_w`` with ``motion``."""
    from solver.validation import minimal_periodic_extent

    width, a = 1e-3, 1e-3 / 8
    dx = width / 16
    nu = 1e-6
    v_mean = 12.7 * nu / a
    return SimulationConfig(
        domain=ChannelDomain(width=width, length=2 * width, depth=minimal_periodic_extent(dx, 1.4)),
        spacing=dx, body_force=(12 * nu * v_mean / width**2, 0, 0), initial_velocity="steady",
        time=TimeConfig(end_time=1.0, sample_interval=1.0),
        bodies=(BodyConfig.cylinder(a, (width, y_over_w * width, 0.0), motion=motion),))


def test_laterally_held_cylinder_moves_with_the_flow_and_feels_the_lift_towards_the_wall(device):
    """Held at y/w = 0.4 (motion "lateral_held"), the drift test's cylinder keeps its lateral
    position exactly, travels along the flow, spins with the flow (omega_z < 0, of the order of
    half the vorticity, 61 rad/s there), and the mean lateral force on it over 300 steps
    (t* = 0.4) points towards the wall, the lift that drives the free cylinder's drift.
    Measured: -4.5e-8 N averaged over steps 50-300 (the per-step force is noisy, +-1e-7 N). The
    mean force since the last reset of the impulse is the time-step-weighted mean of the steps'."""
    config = _held_cylinder("lateral_held")
    sim = Simulation(config, device=device)
    start = sim.bodies.sample()
    lateral_force, steps = [], []
    for k in range(300):
        if k == 50:
            sim.bodies.reset_impulse()
        steps.append(sim.dt)  # the step about to be taken (a health check may change the next)
        sim.step()
        lateral_force.append(sim.bodies.sample()["force"][0, 1])
    end = sim.bodies.sample()
    weighted = np.average(lateral_force[50:], weights=steps[50:])
    assert end["mean_force"][0, 1] == pytest.approx(weighted, rel=1e-4)
    assert end["position"][0, 1] == start["position"][0, 1] and end["position"][0, 2] == start["position"][0, 2]
    assert np.all(end["velocity"][0, 1:] == 0)
    assert end["travel"][0] > 0.2e-3
    assert -100 < end["angular_velocity"][0, 2] < -30
    assert np.mean(lateral_force[50:]) < 0


def test_cylinder_released_from_rest_into_the_flow_lags_it_and_moves_towards_the_centre(device):
    """Released from rest (velocity and angular velocity zero) at y/w = 0.4 in the steady flow of
    the drift test, the cylinder is dragged along but lags the fluid, and a body lagging a shear
    flow is lifted towards the faster fluid (Saffman 1965): towards the centreline, the opposite of
    the drift of a cylinder that starts with the fluid. Measured over 150 steps (t* = 0.2): u_x =
    0.113 m/s against 0.142 for the co-moving start, y/w 0.4 -> 0.406 (co-moving: 0.3995)."""
    config = _held_cylinder("free")
    body = dataclasses.replace(config.bodies[0], velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0))
    sim = Simulation(dataclasses.replace(config, bodies=(body,)), device=device)
    assert np.all(sim.bodies.sample()["velocity"] == 0) and np.all(sim.bodies.sample()["angular_velocity"] == 0)
    v_mean = laminar_mean_velocity(config.domain, config.fluid, config.body_force)
    local_flow = 6 * v_mean * 0.4 * 0.6  # the laminar profile 6 V y/w (1 - y/w) at the release [m/s]
    for _ in range(150):
        sim.step()
    sample = sim.bodies.sample()
    assert 0.5 * local_flow < sample["velocity"][0, 0] < 0.9 * local_flow
    assert sample["position"][0, 1] / 1e-3 > 0.403 and sample["velocity"][0, 1] > 0


def test_cylinder_drift_converges_with_the_acoustic_time_step(device):
    """The acoustic limit C h / (c_s + |v|max) sets the step of every migration run under the
    midpoint rule (the Segre-Silberberg channel's is 1/11 of its viscous limit; under the
    Adams-Bashforth scheme at C = 0.6 from a = 4 dx on the viscous limit does). The drift test's
    cylinder, released at y/w = 0.4, drifts over t* = 0.3 by nearly the same amount with the safety factor C = 0.25
    (the default) and 0.4 (1.6 times fewer steps, the sound speed kept at 10 V_max), and the density
    error stays below 1%: the fluid-body step is stable there and its drift within 10% of the
    shorter step's. Measured: 226 and 141 steps, lateral displacements 1.14e-3 w and 1.19e-3 w (4.3%
    apart), density errors 0.19% and 0.16%. Over whole runs at a = 5 dx the longer step moves the
    trajectory by up to 1% (reports/README.md, scales cpu_time_step and cpu_courant_long), so the
    default stays 0.25. The Adams-Bashforth scheme at C = 0.4 (141 steps of one rate evaluation
    each, a quarter of the midpoint rule's evaluations at 0.25) drifts 1.16e-3 w, 2.0% from the
    midpoint rule at 0.25; at C = 0.6 (94 steps, segre_silberberg's paper_fast scale) 4.4% from it,
    as close as the midpoint rule at 0.4."""
    base = _held_cylinder("free")
    width, t_star = base.domain.width, convective_time(base.domain, base.fluid, base.body_force)
    displacements, steps = {}, {}
    for scheme, courant in (("midpoint", 0.25), ("midpoint", 0.4), ("adams_bashforth3", 0.4), ("adams_bashforth3", 0.6)):
        config = dataclasses.replace(base, time=dataclasses.replace(base.time, courant=courant, integrator=scheme))
        sim = Simulation(config, device=device)
        steps[scheme, courant] = 0
        while sim.time < 0.3 * t_star:
            sim.step()
            steps[scheme, courant] += 1
        displacements[scheme, courant] = 0.4 - sim.bodies.sample()["position"][0, 1] / width
        assert np.max(np.abs(sim.fluid_state()["rho"] / config.fluid.density - 1)) < 0.01
    reference = displacements["midpoint", 0.25]
    assert steps["midpoint", 0.25] / steps["midpoint", 0.4] == pytest.approx(1.6, rel=0.05)
    assert steps["adams_bashforth3", 0.4] == steps["midpoint", 0.4]
    assert reference > 8e-4
    assert displacements["midpoint", 0.4] == pytest.approx(reference, rel=0.1)
    assert displacements["adams_bashforth3", 0.4] == pytest.approx(reference, rel=0.05)
    assert steps["midpoint", 0.25] / steps["adams_bashforth3", 0.6] == pytest.approx(2.4, rel=0.05)
    assert displacements["adams_bashforth3", 0.6] == pytest.approx(reference, rel=0.1)


def test_laterally_held_body_without_rotation_neither_moves_across_nor_turns(device):
    config = _held_cylinder("lateral_held_no_rotation")
    sim = Simulation(config, device=device)
    for _ in range(20):
        sim.step()
    sample = sim.bodies.sample()
    assert sample["position"][0, 1] == pytest.approx(0.4e-3, rel=1e-6)
    assert np.all(sample["velocity"][0, 1:] == 0) and sample["velocity"][0, 0] > 0
    assert np.all(sample["angular_velocity"][0] == 0)


def test_lateral_hold_needs_walls():
    with pytest.raises(ValueError, match=r"bodies\[0\]\.motion.*needs walls"):
        box([BodyConfig.sphere(3 * DX, (6 * DX,) * 3, motion="lateral_held")])


def test_body_through_a_wall_stops_the_run(device):
    """Validation keeps bodies off the walls at the start; the health check (here after every
    step) stops a run whose body got through one."""
    config = _couette(BodyConfig.sphere(3 * DX, (6 * DX, 10 * DX, 6 * DX)),
                      ).replace(time=TimeConfig(end_time=0.05, sample_interval=0.05, control_interval=1))
    sim = Simulation(config, device=device)
    x = sim.bodies.position.numpy()
    x[0, 1] = 1.5 * DX  # the sphere's surface now lies below the wall y = 0
    sim.bodies.position.assign(x)
    from solver import SimulationDiverged

    with pytest.raises(SimulationDiverged, match="crossed a wall"):
        sim.run()


def test_snapshots_are_vtk_files_paraview_reads(tmp_path, device):
    import meshio

    from solver.snapshots import SnapshotWriter

    config = _couette(BodyConfig.sphere(3 * DX, (6 * DX, 10 * DX, 6 * DX))).replace(
        time=TimeConfig(end_time=0.02, sample_interval=0.01))
    writer = SnapshotWriter(tmp_path, [0.0, 0.02], config)
    sim = Simulation(config, device=device)
    ds = sim.run(writer)
    assert [p.name for p in writer.written] == ["snapshot_markers_00000.vtu", "snapshot_bodies_00000.vtu",
                                                "snapshot_markers_00001.vtu", "snapshot_bodies_00001.vtu"]
    markers = meshio.read(writer.written[2])
    assert len(markers.points) == sim.marker_count
    assert set(markers.point_data) == {"velocity", "pressure", "density", "kind"}
    bodies = meshio.read(writer.written[3])
    np.testing.assert_allclose(bodies.points[0], ds.body_position.values[-1, 0], rtol=1e-6)
    np.testing.assert_allclose(bodies.point_data["orientation"][0], ds.body_quaternion.values[-1, 0], rtol=1e-6)
    with pytest.raises(ValueError, match="must be a sample time"):
        SnapshotWriter(tmp_path, [0.015], config)
