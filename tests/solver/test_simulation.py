"""Simulation behaviour: determinism, sampling, the dataset's contents, and divergence detection."""

import numpy as np
import pytest

from solver import FluidConfig, Simulation, SimulationDiverged, TimeConfig
from solver.validation import transient_poiseuille_config


def short(**changes):
    return transient_poiseuille_config(markers_across=10, end_time=0.05, sample_interval=0.02).replace(**changes)


def test_same_config_same_result(device):
    """Deterministic: the sort is stable, the sums run in a fixed order, no atomic sums."""
    a = Simulation(short(), device=device).run()
    b = Simulation(short(), device=device).run()
    for name in ("velocity_profile", "kinetic_energy", "max_density_deviation", "time_step"):
        np.testing.assert_array_equal(a[name].values, b[name].values)


def test_samples_land_on_sample_times_and_observer_sees_them(device):
    seen = []
    ds = Simulation(short(), device=device).run(lambda s: seen.append(s.time))
    np.testing.assert_allclose(ds.time.values, [0.0, 0.02, 0.04, 0.05], rtol=0, atol=1e-12)
    np.testing.assert_allclose(seen, ds.time.values, atol=1e-12)
    assert np.all(np.diff(ds.step.values) > 0)


def test_dataset_carries_units_and_physical_parameters(device):
    config = short()
    ds = Simulation(config, device=device).run()
    for name in ("time", "time_step", "kinetic_energy", "max_density_deviation", "velocity_profile",
                 "analytic_velocity_profile", "profile_coordinate"):
        assert "units" in ds[name].attrs, name
    assert ds.sizes["profile_bin"] == 10
    assert ds.attrs["width"] == config.domain.width
    assert ds.attrs["reynolds_number"] == pytest.approx(1000 * (5e-3 * 4e-6 / 12e-6) * 2e-3 / 1e-3)
    assert type(config).from_json(ds.attrs["config_json"]) == config
    assert ds.kinetic_energy.values[-1] > 0
    assert ds.max_density_deviation.values.max() < 0.01


def test_fixed_time_step_past_the_stable_limit_is_a_cfl_violation(device):
    config = short(time=TimeConfig(end_time=1.0, sample_interval=1.0, fixed_time_step=0.03))
    with pytest.raises(SimulationDiverged) as err:
        Simulation(config, device=device).run()
    assert "CFL violated" in err.value.cause
    assert err.value.step == config.time.control_interval
    assert err.value.time == pytest.approx(err.value.step * 0.03)


def test_sound_speed_far_below_the_flow_speed_diverges(device):
    """c_s 500 times too small: the flow outruns the weakly compressible model and the run stops."""
    config = short(fluid=FluidConfig(reference_velocity=5e-6), time=TimeConfig(end_time=1.0, sample_interval=1.0))
    with pytest.raises(SimulationDiverged) as err:
        Simulation(config, device=device).run()
    assert err.value.step > 0 and err.value.time > 0
    assert any(word in err.value.cause for word in ("Mach", "rho/rho0", "NaN", "left the domain"))


@pytest.mark.parametrize("poison, cause", [("nan", "NaN"), ("escape", "left the domain")])
def test_broken_state_is_caught_at_the_next_health_check(poison, cause, device):
    sim = Simulation(short(), device=device)
    x, v = sim.markers.x.numpy(), sim.markers.v.numpy()
    fluid = np.nonzero(sim.markers.kind.numpy() == 0)[0][5]
    if poison == "nan":
        v[fluid] = np.nan
        sim.markers.v.assign(v)
    else:
        x[fluid, 1] = -1.0  # far below the bottom wall
        sim.markers.x.assign(x)
    with pytest.raises(SimulationDiverged, match=cause):
        sim.run()


def test_neighbour_reach_changes_only_round_off(device):
    """Cells of half a support (reach 2) and of a whole support (reach 1) find the same pairs; over
    ten steps the states agree to float32 round-off."""
    config = short(jitter=0.05, seed=2)
    a, b = Simulation(config, device=device, neighbour_reach=1), Simulation(config, device=device, neighbour_reach=2)
    for _ in range(10):
        a.step()
        b.step()
    sa, sb = a.state(), b.state()
    np.testing.assert_allclose(sa["x"], sb["x"], rtol=0, atol=1e-6 * config.spacing)
    np.testing.assert_allclose(sa["v"], sb["v"], rtol=0, atol=1e-5 * np.abs(sa["v"]).max())
    np.testing.assert_allclose(sa["rho"], sb["rho"], rtol=1e-6)
