"""A body's slip and spin against the undisturbed flow: the profile's quadratic, the flow at the centre against a
numerical curl, its scaling to the measured flow rate, the ratios of bodies moved by hand, the theories' yardsticks,
the late-time summary of a run and of a collection."""

import numpy as np
import pytest

from analysis import collect, motion

from .synthetic import TABLE3, mean_velocity, run_dataset, write_campaign

TIMES = np.linspace(0.0, 1.0, 9)


def pipe_run(lateral, seed=0, **options):
    """A pipe run whose bodies sit at constant r/R ``lateral`` (one per entry) at random angles."""
    lateral = np.tile(np.asarray(lateral, float), (len(TIMES), 1))
    return run_dataset(TIMES, lateral, np.zeros_like(lateral), seed=seed, **options)


def test_the_quadratic_through_the_nearest_bins_is_exact_for_a_parabola_and_skips_padding():
    """u = 3 - 2 n + 5 n^2 sampled in 7 bins (two NaN bins of padding after them): u, u' and u'' anywhere, beyond the
    outer bins too; a missing point or a profile of fewer than three bins gives NaN."""
    centres = np.append(np.linspace(0.05, 0.95, 7), [np.nan, np.nan])
    profile = np.where(np.isfinite(centres), 3 - 2 * centres + 5 * centres**2, np.nan)[None, :]
    at = np.array([[0.0, 0.11, 0.5, 0.93, 1.0, np.nan]])
    u, du, d2u = motion.profile_at(centres, profile, at)
    finite = at[0, :5]
    assert np.allclose(u[0, :5], 3 - 2 * finite + 5 * finite**2, rtol=1e-12)
    assert np.allclose(du[0, :5], -2 + 10 * finite, rtol=1e-10)
    assert np.allclose(d2u[0, :5], 10.0, rtol=1e-10)
    assert np.isnan([u[0, 5], du[0, 5], d2u[0, 5]]).all()
    assert np.isnan(motion.profile_at(centres[:2], profile[:, :2], at)[0]).all()


def laminar_pipe_velocity(point, mean, radius):
    """u_x of the laminar pipe flow at a point (x, y, z) [m/s]."""
    return 2 * mean * (1 - (point[1] ** 2 + point[2] ** 2) / radius**2)


def numerical_half_vorticity(velocity, point, step=1e-7):
    """Half the curl of the field (velocity(p), 0, 0) at ``point`` by central differences: (0, du/dz, -du/dy) / 2."""
    def derivative(axis):
        offset = np.zeros(3)
        offset[axis] = step
        return (velocity(point + offset) - velocity(point - offset)) / (2 * step)
    return 0.5 * np.array([0.0, derivative(2), -derivative(1)])


def test_pipe_flow_at_a_centre_is_the_laminar_profile_with_its_curl():
    """At bodies on several radii: u = 2V(1 - r^2/R^2), half the vorticity as a central-difference curl gives it
    (1e-6 relative), the shear rate |du/dr| = 4V r/R^2 and lap u = -8V/R^2."""
    ds = pipe_run([0.1, 0.45, 0.62, 0.8], seed=4)
    V, R = ds.attrs["mean_velocity"], ds.attrs["radius"]
    flow = motion.undisturbed_flow(ds).isel(run=0, time=3)
    for b in range(4):
        point = ds["body_position"].isel(time=3, body=b).values
        u = lambda p: laminar_pipe_velocity(p, V, R)
        assert float(flow["velocity"][b]) == pytest.approx(u(point), rel=1e-12)
        expected = numerical_half_vorticity(u, point)
        assert np.allclose(flow["half_vorticity"][b].values, expected, rtol=1e-6, atol=1e-9 * np.abs(expected).max())
        r = np.hypot(point[1], point[2])
        assert float(flow["shear_rate"][b]) == pytest.approx(4 * V * r / R**2, rel=1e-12)
        assert float(flow["laplacian"][b]) == pytest.approx(-8 * V / R**2, rel=1e-9)


def test_the_undisturbed_flow_follows_a_start_up_profile_and_the_measured_flow_rate():
    """A plug-like start-up profile u = U (1 - (r/R)^8) as the laminar solution: u at the centre follows it (within the
    quadratic's error over bins of R/12). Where the run sampled a bulk velocity of 0.9 of the profile's section mean,
    the flow is that profile scaled by 0.9; where the sample is NaN, unscaled."""
    ds = pipe_run([0.3, 0.6])
    V, R = ds.attrs["mean_velocity"], ds.attrs["radius"]
    centres = ds["profile_coordinate"].values / R
    plug = V * (1 - centres**8)
    ds["analytic_velocity_profile"] = ds["analytic_velocity_profile"].copy(data=np.tile(plug, (len(TIMES), 1)))
    expected = V * (1 - np.array([0.3, 0.6]) ** 8)
    assert motion.undisturbed_flow(ds)["velocity"].isel(run=0, time=0).values == pytest.approx(expected, rel=2e-3)
    section_mean = np.sum(plug * centres) / np.sum(centres)
    ds["bulk_velocity"] = ("time", np.full(len(TIMES), 0.9 * section_mean))
    ds["bulk_velocity"][0] = np.nan
    u = motion.undisturbed_flow(ds)["velocity"].isel(run=0).values
    assert u[0] == pytest.approx(expected, rel=2e-3) and u[1:] == pytest.approx(0.9 * np.tile(u[0], (8, 1)), rel=1e-12)


def test_a_body_moving_and_turning_with_the_fluid_has_ratios_of_one_and_a_still_one_zero():
    """Body 0 moves with u at its centre and turns at half the vorticity: slip 1, spin 1; body 1 holds still: slip 0,
    spin 0; body 2 turns the other way at twice the rate: spin -2, whatever the angle of its radius."""
    ds = pipe_run([0.5, 0.6, 0.7], seed=7)
    flow = motion.undisturbed_flow(ds).isel(run=0)
    velocity = ds["body_velocity"].values.copy()
    omega = ds["body_angular_velocity"].values.copy()
    velocity[:, 0, 0] = flow["velocity"].values[:, 0]
    omega[:, 0] = flow["half_vorticity"].values[:, 0]
    omega[:, 2] = -2 * flow["half_vorticity"].values[:, 2]
    ds["body_velocity"] = ds["body_velocity"].copy(data=velocity)
    ds["body_angular_velocity"] = ds["body_angular_velocity"].copy(data=omega)
    ratios = motion.relative_motion(ds).isel(run=0)
    slip, spin = ratios["slip_ratio"].values, ratios["spin_ratio"].values
    assert np.allclose(slip[:, 0], 1.0) and np.allclose(slip[:, 1], 0.0)
    assert np.allclose(spin[:, 0], 1.0) and np.allclose(spin[:, 1], 0.0) and np.allclose(spin[:, 2], -2.0)


def test_on_the_axis_the_fluid_does_not_turn_and_the_spin_ratio_is_undefined():
    """At r/R = 0.01 half the vorticity is 1% of the wall's, below MIN_VORTICITY_FRACTION: NaN, not a huge ratio."""
    ds = pipe_run([0.01, 0.5])
    ds["body_angular_velocity"][:] = 1e-3
    ratio = motion.relative_motion(ds)["spin_ratio"].isel(run=0)
    assert np.isnan(ratio.values[:, 0]).all() and np.isfinite(ratio.values[:, 1]).all()


def test_a_channel_between_moving_walls_has_the_curl_of_its_profile():
    """Walls at -0.01 and +0.03 m/s and a mean flow U: u(y) = u_b + (u_t - u_b) eta + 6 U_p eta (1 - eta),
    U_p = U - (u_b + u_t)/2, as its laminar profile; at the bodies u, half the vorticity -u'(y)/2 along z as the
    central-difference curl gives it, and lap u = -12 U_p / w^2."""
    ds = run_dataset(TIMES, np.tile([0.2, 0.5, 0.85], (len(TIMES), 1)), np.zeros((len(TIMES), 3)), domain="channel",
                     shapes="cylinder", depth=4e-4, seed=2)
    bottom, top = -0.01, 0.03
    U, w = ds.attrs["mean_velocity"], ds.attrs["width"]
    pressure_driven = U - 0.5 * (bottom + top)

    def u(point):
        eta = point[1] / w
        return bottom + (top - bottom) * eta + 6 * pressure_driven * eta * (1 - eta)

    bins = np.array([u(np.array([0.0, c, 0.0])) for c in ds["profile_coordinate"].values])
    ds["analytic_velocity_profile"] = ds["analytic_velocity_profile"].copy(data=np.tile(bins, (len(TIMES), 1)))
    flow = motion.undisturbed_flow(ds).isel(run=0, time=0)
    for b in range(3):
        point = ds["body_position"].isel(time=0, body=b).values
        assert float(flow["velocity"][b]) == pytest.approx(u(point), rel=1e-10)
        expected = numerical_half_vorticity(u, point)
        assert np.allclose(flow["half_vorticity"][b].values, expected, rtol=1e-6, atol=1e-12)
    assert np.allclose(flow["laplacian"], -12 * pressure_driven / w**2, rtol=1e-8)


def test_theory_yardsticks_of_a_sphere_and_none_for_a_cylinder():
    """Faxen on the axis: 1 - (2/3)(a/R)^2; Meibohm et al.'s spin: 1 at Re_s = 0, 1 - 0.108 at Re_s = 1; Re_s = s a^2
    rho / mu; a cylinder gets NaN for both yardsticks."""
    ds = pipe_run([0.0, 0.6], body_radius=TABLE3["body_radius"])
    a, R = TABLE3["body_radius"], TABLE3["radius"]
    faxen = motion.relative_motion(ds)["faxen_slip_ratio"].isel(run=0, time=0).values
    assert faxen[0] == pytest.approx(1 - (2 / 3) * (a / R) ** 2, rel=1e-9)
    assert motion.inertial_spin_ratio(0.0) == 1.0
    assert motion.inertial_spin_ratio(np.array([1.0]))[0] == pytest.approx(0.892)
    V = mean_velocity()
    reynolds = motion.relative_motion(ds)["shear_reynolds_number"].isel(run=0, time=0).values
    assert reynolds[1] == pytest.approx(4 * V * 0.6 / R * a**2 * TABLE3["density"] / TABLE3["viscosity"], rel=1e-9)
    channel = run_dataset(TIMES, np.full((len(TIMES), 1), 0.3), np.zeros((len(TIMES), 1)), domain="channel",
                          shapes="cylinder", depth=4e-4)
    assert np.isnan(motion.relative_motion(channel)["faxen_slip_ratio"].values).all()
    assert np.isnan(motion.motion_summary(channel)["inertial_spin_ratio"].values).all()


def test_a_duct_or_a_run_without_a_laminar_profile_is_refused():
    ds = pipe_run([0.5])
    with pytest.raises(ValueError, match="analytic_velocity_profile"):
        motion.undisturbed_flow(ds.drop_vars("analytic_velocity_profile"))
    ds.attrs["domain_kind"] = "duct"
    ds.attrs["width"] = ds.attrs["radius"]
    with pytest.raises(ValueError, match="duct"):
        motion.undisturbed_flow(ds)


def test_summary_averages_the_last_window_of_each_run_of_a_collection(tmp_path):
    """Two runs, the second sampled over half the span: each body's slip is the mean over its own run's last quarter
    (a slip rising linearly in time from 0.9 to 1.0), its motion kept, the lateral position its r/R."""
    runs = []
    for seed, samples in ((1, 9), (2, 5)):
        ds = pipe_run([0.55], seed=seed, motions="free")
        ds = ds.isel(time=slice(0, samples))
        flow = motion.undisturbed_flow(ds).isel(run=0)
        slip = np.linspace(0.9, 1.0, samples)
        velocity = ds["body_velocity"].values.copy()
        velocity[:, 0, 0] = slip * flow["velocity"].values[:, 0]
        ds["body_velocity"] = ds["body_velocity"].copy(data=velocity)
        runs.append({"dataset": ds})
    collection = collect(write_campaign(tmp_path, runs))
    summary = motion.motion_summary(collection, window=0.25)
    assert summary.sizes == {"run": 2, "body": 1}
    end_full, end_half = 1.0, 0.5
    late_full = np.linspace(0.9, 1.0, 9)[TIMES >= end_full - 0.25 * end_full]
    late_half = np.linspace(0.9, 1.0, 5)[TIMES[:5] >= end_half - 0.25 * end_half]
    assert summary["slip_ratio"].values[:, 0] == pytest.approx([late_full.mean(), late_half.mean()], rel=1e-9)
    assert summary["lateral_position"].values[:, 0] == pytest.approx([0.55, 0.55])
    assert list(summary["motion"].values[:, 0]) == ["free", "free"]
    single = motion.motion_summary(runs[0]["dataset"], window=0.25)
    assert float(single["slip_ratio"][0, 0]) == pytest.approx(late_full.mean(), rel=1e-9)
    with pytest.raises(ValueError, match="late-time window .* must lie in"):
        motion.motion_summary(collection, window=0.0)
