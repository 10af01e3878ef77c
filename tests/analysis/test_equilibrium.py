"""Equilibrium finder: recovers one and two planted annuli, their positions, fractions and bands."""

import numpy as np
import pytest
import xarray as xr

from analysis import equilibrium, equilibrium_by_parameter, equilibrium_from_positions, find_annuli, late_time_positions

from .synthetic import mean_velocity, migrating, run_dataset, uniform_disc


def planted(rng, runs, annuli, *, spread=0.012, background=0.0, max_bodies=16):
    """Late-time positions (run, body): each body on annulus j (centre, probability) with N(0, spread) scatter,
    or with probability ``background`` anywhere in [0.1, 0.9] (a body still migrating)."""
    centres = np.array([c for c, _ in annuli])
    weights = np.array([w for _, w in annuli])
    positions = np.full((runs, max_bodies), np.nan)
    for r in range(runs):
        n = rng.integers(1, max_bodies + 1)
        which = rng.choice(len(annuli), n, p=weights)
        x = rng.normal(centres[which], spread)
        stray = rng.uniform(size=n) < background
        x[stray] = rng.uniform(0.1, 0.9, stray.sum())
        positions[r, :n] = x
    return positions


def test_one_planted_annulus_is_found_with_its_position():
    """Segre-Silberberg-like: every body near r/R = 0.62, 5% strays; one annulus within 0.005, band covering 0.62."""
    rng = np.random.default_rng(1)
    result = equilibrium_from_positions(planted(rng, 40, [(0.62, 1.0)], background=0.05), resamples=1000)
    assert len(result.annuli) == 1
    annulus = result.annuli[0]
    assert annulus.position == pytest.approx(0.62, abs=0.005)
    assert annulus.position_low < 0.62 < annulus.position_high or abs(annulus.position - 0.62) < 0.002
    assert annulus.fraction == pytest.approx(0.95, abs=0.03)
    assert annulus.bodies == pytest.approx(0.95 * result.bodies, rel=0.05)


def test_two_planted_annuli_are_found_with_their_fractions():
    """Matas-like inner annulus: of the 95% of bodies not straying, 30% at r/R = 0.45 and 70% at 0.68: two annuli
    within 0.01, fractions of all bodies within 0.04 of 0.285 and 0.665, the inner band holding its truth."""
    rng = np.random.default_rng(2)
    result = equilibrium_from_positions(planted(rng, 60, [(0.45, 0.3), (0.68, 0.7)], background=0.05),
                                        resamples=1000)
    assert len(result.annuli) == 2
    inner, outer = result.annuli
    assert inner.position == pytest.approx(0.45, abs=0.01) and outer.position == pytest.approx(0.68, abs=0.01)
    assert inner.fraction == pytest.approx(0.285, abs=0.04) and outer.fraction == pytest.approx(0.665, abs=0.04)
    assert inner.fraction_low < 0.285 < inner.fraction_high
    assert result.between == pytest.approx(0.05, abs=0.03)


def test_a_small_inner_annulus_is_still_found_but_noise_is_not():
    rng = np.random.default_rng(3)
    small = planted(rng, 60, [(0.5, 0.08), (0.7, 0.92)])
    assert len(find_annuli(small).means) == 2
    broad = planted(rng, 60, [(0.6, 1.0)], spread=0.06)      # one wide annulus: no spurious split
    assert len(find_annuli(broad).means) == 1
    strays = planted(rng, 60, [(0.6, 1.0)], background=0.2)  # a uniform background makes no annulus of its own
    assert len(find_annuli(strays).means) == 1
    skewed = 0.6 - rng.exponential(0.03, 600)                # still arriving from inside: one annulus, not two
    assert len(find_annuli(skewed).means) == 1


def test_channel_finds_both_symmetric_positions():
    """Plane Poiseuille: cylinders settle at y/w = 0.2745 or 0.7255 (Table 2); both come out, about half each."""
    rng = np.random.default_rng(4)
    result = equilibrium_from_positions(planted(rng, 30, [(0.2745, 0.5), (0.7255, 0.5)], spread=0.004),
                                        lateral_label="y/w", resamples=500)
    assert [round(a.position, 3) for a in result.annuli] == [pytest.approx(0.2745, abs=0.002),
                                                             pytest.approx(0.7255, abs=0.002)]
    assert result.annuli[0].fraction == pytest.approx(0.5, abs=0.1)


def migrating_collection(rng, runs=10, equilibrium_position=0.6, reynolds=60.0):
    times = np.linspace(0.0, 40.0, 81)
    datasets = []
    for i in range(runs):
        lateral, travel = migrating(times, uniform_disc(rng, 6, 0.85), equilibrium_position, 4.0, mean_velocity())
        datasets.append(run_dataset(times, lateral, travel, reynolds=reynolds, seed=i))
    ds = xr.concat(datasets, dim="run", data_vars="all", coords="minimal", compat="override", join="exact")
    return ds.assign_coords(run=np.arange(runs))


def test_late_time_position_is_the_window_mean_and_recovers_the_equilibrium():
    rng = np.random.default_rng(5)
    ds = migrating_collection(rng)
    late = late_time_positions(ds, 0.25)
    lateral = ds["body_radial_position"].transpose("run", "body", "time")
    np.testing.assert_allclose(late.values, lateral.isel(time=slice(60, None)).mean("time").values)
    result = equilibrium(ds, resamples=500)
    assert len(result.annuli) == 1
    assert result.annuli[0].position == pytest.approx(0.6, abs=2e-3)    # exp(-30/4) of the start offsets left
    assert result.median_drift < 1e-3


def test_groups_by_parameter():
    rng = np.random.default_rng(6)
    low = migrating_collection(rng, 6, 0.6).assign_coords({"base.reynolds": ("run", [60.0] * 6)})
    high = migrating_collection(rng, 6, 0.7).assign_coords({"base.reynolds": ("run", [300.0] * 6)})
    ds = xr.concat([low, high], dim="run", data_vars="all", coords="minimal", compat="override", join="exact")
    groups = equilibrium_by_parameter(ds.assign_coords(run=np.arange(12)), "base.reynolds", resamples=300)
    assert [g[0] for g in groups] == [60.0, 300.0]
    assert [round(g[1].annuli[0].position, 2) for g in groups] == [0.6, 0.7]
    with pytest.raises(KeyError, match="not a run coordinate"):
        equilibrium_by_parameter(ds, "base.nothing")


def test_window_out_of_range_is_refused():
    ds = migrating_collection(np.random.default_rng(7), runs=2)
    with pytest.raises(ValueError, match="equilibrium_window"):
        late_time_positions(ds, 0.0)


def test_a_handful_of_bodies_still_gives_one_annulus():
    positions = np.array([[0.61, 0.6, np.nan], [0.59, np.nan, np.nan]])
    result = equilibrium_from_positions(positions, resamples=200)
    assert len(result.annuli) == 1 and result.annuli[0].position == pytest.approx(0.6, abs=0.005)


def pipe_collection(times, start, target, timescale):
    """Runs of one body each, migrating from ``start`` towards ``target`` (r/R) in the paper's pipe."""
    V = mean_velocity(reynolds=60.0)
    runs = []
    for k, (s, t) in enumerate(zip(start, target)):
        lateral, travel = migrating(times, [s], [t], timescale, V)
        runs.append(run_dataset(times, lateral, travel, seed=k))
    return xr.concat(runs, dim="run")


def test_settled_bodies_pass_and_bodies_still_migrating_do_not():
    """Bodies that reached their annulus long ago have settled; the same bodies on a timescale as long as
    the run drift by more than 0.005 in the window and have not; one body of two still moving is enough."""
    times = np.linspace(0.0, 20.0, 81)
    starts, targets = [0.3, 0.8, 0.4, 0.75], [0.6] * 4
    settled, why = equilibrium(pipe_collection(times, starts, targets, 1.0), resamples=200).settled()
    assert settled and why == ""
    moving = equilibrium(pipe_collection(times, starts, targets, 20.0), resamples=200)
    settled, why = moving.settled()
    assert not settled and "of the bodies drift by up to" in why and moving.settling_drift > 0.005
    one_moving = equilibrium(xr.concat([pipe_collection(times, [0.3], [0.6], 1.0),
                                        pipe_collection(times, [0.8], [0.6], 20.0)], dim="run"), resamples=200)
    assert one_moving.median_drift < one_moving.settling_drift and not one_moving.settled()[0]


def test_a_run_too_short_to_migrate_is_not_settled_at_its_release_positions():
    """Pipe runs that stop before L = 0.08 (their bodies, released near r/R = 0.7, barely moved, so
    they barely drift and look like an annulus at 0.7): not settled, and a comparison says so."""
    from analysis.compare import compare_equilibrium
    from analysis.reference import load_reference

    times = np.linspace(0.0, 0.05, 11)
    starts = [0.70, 0.705, 0.71, 0.695, 0.70, 0.702]
    result = equilibrium(pipe_collection(times, starts, [0.6] * len(starts), 50.0), resamples=200)
    assert result.settling_drift < 0.005 and result.distance_reached < 0.08
    settled, why = result.settled()
    assert not settled and "short of L = 0.08" in why
    compared, _ = compare_equilibrium(result, load_reference("segre_silberberg_equilibrium"),
                                      {"reynolds_number": 60.0, "size_ratio": 0.0714}, "pipe")
    assert compared and all(not c.settled and c.not_settled_because == why for c in compared)
