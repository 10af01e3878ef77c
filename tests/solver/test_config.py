"""SimulationConfig: validation names the field and the rule; JSON round trip; dimensionless helpers."""

import dataclasses
import json

import pytest

from solver import (
    BoxDomain, ChannelDomain, DuctDomain, FluidConfig, PipeDomain, SimulationConfig, TimeConfig,
    body_force_for_reynolds, laminar_mean_velocity, reynolds_number,
)

DX = 1e-4


def channel(**changes):
    base = dict(domain=ChannelDomain(width=2e-3, length=1e-3, depth=1e-3), spacing=DX,
                body_force=(5e-3, 0, 0), time=TimeConfig(end_time=1.0, sample_interval=0.1))
    base.update(changes)
    return SimulationConfig(**base)


@pytest.mark.parametrize("config", [
    channel(),
    channel(domain=ChannelDomain(width=2e-3, length=1e-3, depth=1e-3, top_wall_velocity=1e-3), body_force=(0, 0, 0)),
    channel(domain=PipeDomain(radius=1e-3, length=1e-3)),
    channel(domain=DuctDomain(width=1e-3, length=1e-3)),
    channel(domain=BoxDomain(size=(1e-3, 1e-3, 1e-3)), fluid=FluidConfig(reference_velocity=1e-3)),
])
def test_json_round_trip(config):
    text = config.to_json()
    assert SimulationConfig.from_json(text) == config
    assert json.loads(text)["domain"]["kind"] == config.domain.kind


@pytest.mark.parametrize("kernel", ["cubic_spline", "wendland_c2"])
def test_kernel_in_json_only_when_not_the_default(kernel):
    """fluid.kernel came after run ids were handed out (SimulationConfig.LATER_OPTIONS): at its
    default, the cubic spline, it stays out of the JSON, so existing runs keep their ids."""
    config = channel(fluid=FluidConfig(kernel=kernel))
    fluid = json.loads(config.to_json())["fluid"]
    assert fluid.get("kernel") == (None if kernel == "cubic_spline" else kernel)
    assert SimulationConfig.from_json(config.to_json()) == config
    assert SimulationConfig.from_json(config.to_json()).fluid.kernel == kernel


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        channel().spacing = 1.0


@pytest.mark.parametrize("changes, message", [
    (dict(fluid=FluidConfig(viscosity=-1e-3)), "fluid.viscosity: must be a finite number > 0"),
    (dict(fluid=FluidConfig(density=0.0)), "fluid.density"),
    (dict(fluid=FluidConfig(xsph=1.5)), "fluid.xsph: must lie in [0.0, 1.0]"),
    (dict(fluid=FluidConfig(density_diffusion=-0.1)), "fluid.density_diffusion: must lie in [0.0, 1.0]"),
    (dict(fluid=FluidConfig(conserve_volume=1)), "fluid.conserve_volume: must be true or false"),
    (dict(fluid=FluidConfig(kernel="quintic_spline")), "fluid.kernel: must be one of cubic_spline, wendland_c2"),
    (dict(domain=ChannelDomain(width=2e-3, length=5e-4, depth=1e-3)),
     "domain.length: a periodic extent must span at least 3 neighbour cells"),
    (dict(domain=ChannelDomain(width=5e-4, length=1e-3, depth=1e-3)),
     "domain.width: spans 5 marker spacings, fewer than the minimum 8"),
    (dict(domain=ChannelDomain(width=2.05e-3, length=1e-3, depth=1e-3)), "domain.width: must be a whole multiple"),
    (dict(domain=PipeDomain(radius=3e-4, length=1e-3)), "domain.radius: spans 6 marker spacings"),
    (dict(spacing=-1e-4), "spacing: must be a finite number > 0"),
    (dict(smoothing_ratio=3.0), "smoothing_ratio: must lie in [1.0, 2.0]"),
    (dict(initial_velocity="moving"), "initial_velocity: must be one of rest, steady"),
    (dict(time=TimeConfig(end_time=-1.0, sample_interval=0.1)), "time.end_time"),
    (dict(time=TimeConfig(end_time=1.0, sample_interval=0.1, control_interval=0)), "time.control_interval"),
    (dict(time=TimeConfig(end_time=1.0, sample_interval=0.1, integrator="euler")),
     "time.integrator: must be one of midpoint, adams_bashforth3"),
    (dict(body_force=(0, 0, 0)), "fluid.reference_velocity: must be given"),
    (dict(domain=BoxDomain(size=(1e-3, 1e-3, 1e-3)), body_force=(0, 0, 0)), "fluid.reference_velocity"),
])
def test_invalid_values_name_field_and_rule(changes, message):
    with pytest.raises(ValueError) as err:
        channel(**changes)
    assert message in str(err.value)


def test_unknown_kind_and_field_from_dict():
    d = channel().to_dict()
    d["domain"]["kind"] = "annulus"
    with pytest.raises(ValueError, match=r"domain.kind: must be one of channel, pipe, duct, box"):
        SimulationConfig.from_dict(d)
    d = channel().to_dict()
    d["fluid"]["viscosty"] = 1.0
    with pytest.raises(ValueError, match=r"fluid.viscosty: unknown field"):
        SimulationConfig.from_dict(d)
    d = channel().to_dict()
    del d["time"]
    with pytest.raises(ValueError, match=r"time: is required"):
        SimulationConfig.from_dict(d)


def test_reynolds_helpers():
    pipe = PipeDomain(radius=5.6e-3, length=1e-2)
    fluid = FluidConfig(density=1180.0, viscosity=0.05)
    force = body_force_for_reynolds(pipe, fluid, 60.0)
    assert reynolds_number(pipe, fluid, force) == pytest.approx(60.0, rel=1e-12)
    # Hagen-Poiseuille: V = f R^2 / (8 nu), Re = rho V 2R / mu
    v = 60.0 * fluid.viscosity / (fluid.density * 2 * pipe.radius)
    assert force[0] == pytest.approx(8 * fluid.kinematic_viscosity * v / pipe.radius**2, rel=1e-12)
    gap = ChannelDomain(width=2e-3, length=1e-3, depth=1e-3)
    assert laminar_mean_velocity(gap, FluidConfig(), (5e-3, 0, 0)) == pytest.approx(5e-3 * 4e-6 / (12 * 1e-6))
    assert reynolds_number(gap, FluidConfig(), (5e-3, 0, 0)) == pytest.approx(1000 * 5e-3 * 4e-6 / 12e-6 * 2e-3 / 1e-3)


def test_sound_speed_from_laminar_maximum():
    c = channel()
    assert c.reference_velocity == pytest.approx(5e-3 * 4e-6 / (8 * 1e-6), rel=1e-6)  # u_max = f w^2 / (8 nu)
    assert c.sound_speed == pytest.approx(10 * c.reference_velocity)
    assert c.wall_layers == 3  # ceil(2 h / dx) with h = 1.4 dx


from solver import BodyConfig  # noqa: E402


@pytest.mark.parametrize("bodies, message", [
    ((BodyConfig.sphere(3e-4, (5e-4, 1.9e-3, 5e-4)),), "bodies[0]: overlaps a wall"),
    ((BodyConfig.sphere(3e-4, (5e-4, 1e-3, 5e-4)), BodyConfig.sphere(3e-4, (5e-4, 1.5e-3, 5e-4))),
     "bodies[0]: overlaps bodies[1]"),
    ((BodyConfig.sphere(3e-4, (5e-4, 1e-3, 5e-4)), BodyConfig.sphere(3e-4, (9.5e-4, 1e-3, 5e-4))),
     "bodies[0]: overlaps bodies[1]"),  # across the periodic x face
    ((BodyConfig.sphere(4.8e-4, (5e-4, 1e-3, 5e-4)),), "bodies[0]: does not fit the domain"),
    ((BodyConfig.sphere(1e-4, (5e-4, 1e-3, 5e-4)),), "bodies[0].radii: the smallest semi-axis must span at least 2"),
    ((BodyConfig(shape="cube", radii=(3e-4,) * 3, position=(5e-4, 1e-3, 5e-4)),), "bodies[0].shape: must be one of"),
    ((BodyConfig(shape="sphere", radii=(3e-4, 2e-4, 3e-4), position=(5e-4, 1e-3, 5e-4)),), "must be equal for a sphere"),
    ((BodyConfig.sphere(3e-4, (5e-4, 1e-3, 5e-4), orientation=(0, 0, 0, 2)),), "bodies[0].orientation: must be a unit"),
    ((BodyConfig.sphere(3e-4, (5e-4, 1e-3, 5e-4), motion="spinning"),), "bodies[0].motion: must be one of"),
    ((BodyConfig.sphere(3e-4, (1.2e-3, 1e-3, 5e-4)),), "bodies[0].position: its x must lie in [0, 0.001)"),
    ((BodyConfig(shape="ellipsoid", radii=(6e-4, 2e-4, 2e-4), position=(5e-4, 1e-3, 5e-4)),),
     "bodies[0]: does not fit the domain"),
])
def test_invalid_bodies_name_the_body_and_rule(bodies, message):
    with pytest.raises(ValueError) as err:
        channel(bodies=bodies)
    assert message in str(err.value)


def test_cylinders_only_in_channels_and_bodies_round_trip():
    with pytest.raises(ValueError, match="bodies\\[0\\].shape: a cylinder spans the periodic depth of a channel"):
        channel(domain=PipeDomain(radius=1e-3, length=1e-3), bodies=(BodyConfig.cylinder(3e-4, (5e-4, 0, 0)),))
    with pytest.raises(ValueError, match="overlaps the pipe wall"):
        channel(domain=PipeDomain(radius=1e-3, length=1e-3), bodies=(BodyConfig.sphere(3e-4, (5e-4, 6e-4, 5e-4)),))
    config = channel(bodies=(BodyConfig.cylinder(3e-4, (5e-4, 8e-4, 0.0)),
                             BodyConfig(shape="ellipsoid", radii=(2e-4, 2e-4, 3e-4), position=(5e-4, 1.5e-3, 5e-4),
                                        orientation=(0.0, 0.0, 0.0, 1.0), motion="no_rotation", density=1100.0)))
    assert SimulationConfig.from_json(config.to_json()) == config
