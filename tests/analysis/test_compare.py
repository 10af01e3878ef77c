"""Comparisons: equilibrium against reference values (difference, in-band), distributions by total variation distance."""

import numpy as np
import pytest

from analysis import compare_distribution, compare_equilibrium, compare_inner_annulus, equilibrium_from_positions
from analysis.compare import matches
from analysis.distributions import bin_measure, distribution_from_positions
from analysis.reference import load_reference

from .test_equilibrium import planted


def settled(position, rng, runs=40, spread=0.01):
    positions = planted(rng, runs, [(position, 1.0)], spread=spread)
    return equilibrium_from_positions(positions, drift=np.zeros_like(positions), resamples=500)


def test_equilibrium_against_segre_silberberg():
    """Runs at Re 60 settled at r/R = 0.60: the reference 0.6 lies in the band; at 0.66 it does not, difference +0.06."""
    reference = load_reference("segre_silberberg_equilibrium")
    conditions = {"reynolds_number": 60.0, "size_ratio": 0.1}
    rng = np.random.default_rng(0)
    [hit], unmatched = compare_equilibrium(settled(0.6, rng), reference, conditions, "pipe")
    assert hit.inside and abs(hit.difference) < 0.005 and not unmatched
    assert hit.source.startswith("Segre & Silberberg")
    [miss], _ = compare_equilibrium(settled(0.66, rng), reference, conditions, "pipe")
    assert not miss.inside and miss.difference == pytest.approx(0.06, abs=0.005)
    assert miss.difference_low == pytest.approx(miss.low - 0.6)


def test_conditions_outside_the_reference_do_not_match():
    reference = load_reference("segre_silberberg_equilibrium")
    compared, unmatched = compare_equilibrium(settled(0.6, np.random.default_rng(1)), reference,
                                              {"reynolds_number": 1000.0}, "pipe")
    assert not compared and "outside [2, 700]" in unmatched[0]["reason"]
    assert matches({"size_ratio": 0.25}, {"size_ratio": 0.26})[0]
    assert not matches({"size_ratio": 0.25}, {"size_ratio": 0.3})[0]
    assert matches({"distance_ratio": 5.71}, {"distance_ratio": np.nan}) == (False, "the runs have no distance_ratio")


def test_channel_compares_each_table2_row_with_the_nearest_position():
    rng = np.random.default_rng(2)
    result = equilibrium_from_positions(planted(rng, 30, [(0.276, 0.5), (0.724, 0.5)], spread=0.004),
                                        lateral_label="y/w", resamples=500)
    compared, unmatched = compare_equilibrium(result, load_reference("paper_table2_cylinder_equilibrium"),
                                              {"reynolds_number": 102.0, "size_ratio": 0.125}, "channel")
    assert [c.annulus for c in compared] == [0, 0, 0, 1] and not unmatched
    inamuro = compared[0]
    assert inamuro.relative_difference == pytest.approx(inamuro.difference / 0.2745)
    assert inamuro.difference_over_half_width == pytest.approx(2 * inamuro.difference)
    assert compare_equilibrium(result, load_reference("segre_silberberg_equilibrium"), {}, "channel")[0] == []


def test_table2_measures_the_difference_over_the_half_width():
    """The paper's own 0.2785 is 1.5% from Inamuro's 0.2745 by value but 0.8% of the channel's half
    width, the measure by which section 3.2 calls it within 1%; in a pipe r/R is already over the half width."""
    rng = np.random.default_rng(3)
    paper = equilibrium_from_positions(planted(rng, 30, [(0.2785, 1.0)], spread=0.001), lateral_label="y/w",
                                       resamples=200)
    inamuro = compare_equilibrium(paper, load_reference("paper_table2_cylinder_equilibrium"),
                                  {"reynolds_number": 102.0, "size_ratio": 0.125}, "channel")[0][0]
    assert inamuro.label.startswith("Inamuro")
    assert inamuro.relative_difference == pytest.approx(0.0146, abs=0.001)
    assert inamuro.difference_over_half_width == pytest.approx(0.0080, abs=0.0007)
    assert not inamuro.mirrored
    pipe = compare_equilibrium(settled(0.62, rng), load_reference("segre_silberberg_equilibrium"),
                               {"reynolds_number": 60.0, "size_ratio": 0.1}, "pipe")[0][0]
    assert pipe.difference_over_half_width == pytest.approx(pipe.difference)
    assert pipe.relative_difference == pytest.approx(pipe.difference / 0.6)
    assert not pipe.mirrored


def test_a_channel_run_on_one_side_is_compared_mirrored_with_the_other_sides_references():
    """Plane Poiseuille flow is symmetric about y/w = 0.5: bodies released on one side only are set
    against a reference on the other side through 1 - y/w, and the comparison says so; a reference
    on their own side is never compared across the centreline."""
    rng = np.random.default_rng(3)
    conditions = {"reynolds_number": 102.0, "size_ratio": 0.125}
    table2 = load_reference("paper_table2_cylinder_equilibrium")
    wall_side = equilibrium_from_positions(planted(rng, 30, [(0.2785, 1.0)], spread=0.001), lateral_label="y/w",
                                           resamples=200)
    compared, unmatched = compare_equilibrium(wall_side, table2, conditions, "channel")
    assert not unmatched and [c.mirrored for c in compared] == [False, False, False, True]
    pazouki = compared[3]
    assert pazouki.reference_value == 0.7215 and pazouki.simulated == pytest.approx(1 - wall_side.annuli[0].position)
    assert pazouki.difference == pytest.approx(0.0, abs=0.002)
    assert (pazouki.low, pazouki.high) == pytest.approx((1 - wall_side.annuli[0].position_high,
                                                        1 - wall_side.annuli[0].position_low))
    far_side = equilibrium_from_positions(planted(rng, 30, [(0.7226, 1.0)], spread=0.001), lateral_label="y/w",
                                          resamples=200)
    compared, _ = compare_equilibrium(far_side, table2, conditions, "channel")
    inamuro = compared[0]
    assert inamuro.mirrored and inamuro.simulated == pytest.approx(0.2774, abs=0.001)
    assert inamuro.difference_over_half_width == pytest.approx(2 * (0.2774 - 0.2745), abs=0.002)
    assert [c.mirrored for c in compared] == [True, True, True, False]


def test_lift_profile_compares_through_its_zero_crossing():
    rng = np.random.default_rng(3)
    [c], _ = compare_equilibrium(settled(0.675, rng), load_reference("matas_2004_fig14_lift_rc30"),
                                 {"reynolds_number": 15.0}, "pipe")
    assert c.reference_value == pytest.approx(0.675) and c.inside


def distribution_reference(tmp_path, centres, density, normalisation="area_density", L=0.69):
    rows = "\n".join(f"distribution,curve,{L},{x},{d},{normalisation},test,Fig. 0,designed"
                     for x, d in zip(centres, density))
    path = tmp_path / "curve.csv"
    path.write_text("kind,label,L,r_over_R,density,normalisation,source,figure_or_table,digitised_how\n" + rows + "\n")
    return load_reference(path)


def designed_distribution(counts_per_bin, runs=10, bins=5):
    """Each run holds the same bodies, at the bin centres, counts_per_bin of them in each bin."""
    centres = (np.arange(bins) + 0.5) / bins
    bodies = np.repeat(centres, counts_per_bin)
    positions = np.tile(bodies, (runs, 1))
    return distribution_from_positions(positions[None], positions, domain_kind="pipe", bins=bins, resamples=300,
                                       section_kind=["L"], section_value=[0.69], section_label=["L = 0.69"])


def test_total_variation_is_zero_for_equal_and_one_for_disjoint_shapes(tmp_path):
    counts = np.array([0, 1, 3, 6, 2])
    dist = designed_distribution(counts)
    centres, measure = dist["bin_centre"].values, bin_measure("pipe", np.linspace(0, 1, 6))
    same = distribution_reference(tmp_path, centres, counts / measure)
    [c], _ = compare_distribution(dist, same, "pipe")
    assert c.distance == pytest.approx(0.0, abs=1e-12) and c.bins_used == 5 and c.section_label == "L = 0.69"
    disjoint = distribution_reference(tmp_path, centres, np.array([1.0, 0, 0, 0, 0]))
    [d], _ = compare_distribution(dist, disjoint, "pipe")
    assert d.distance == pytest.approx(1.0, abs=1e-12)
    elsewhere = distribution_reference(tmp_path, centres, counts / measure, L=0.32)
    assert compare_distribution(dist, elsewhere, "pipe")[1][0]["reason"].startswith("no section at L = 0.32")


def test_total_variation_band_brackets_a_noisy_estimate(tmp_path):
    """Runs sampled from the reference shape: a small distance, with a band that holds it."""
    rng = np.random.default_rng(4)
    positions = planted(rng, 40, [(0.6, 1.0)], spread=0.1)
    dist = distribution_from_positions(positions[None], positions, domain_kind="pipe", bins=10, resamples=500,
                                       section_kind=["L"], section_value=[0.69], section_label=["L = 0.69"])
    centres = dist["bin_centre"].values
    truth = np.exp(-0.5 * ((centres - 0.6) / 0.1) ** 2) / bin_measure("pipe", np.linspace(0, 1, 11))
    [c], _ = compare_distribution(dist, distribution_reference(tmp_path, centres, truth), "pipe")
    assert 0 < c.low <= c.distance <= c.high < 0.15


def test_inner_annulus_check():
    """Two settled annuli at Re 800 and one at Re 300 agree with the onsets (650, 772); two groups of
    bodies still drifting (from releases on either side) test nothing, and say why."""
    rng = np.random.default_rng(5)
    positions = planted(rng, 40, [(0.45, 0.3), (0.7, 0.7)])
    two = equilibrium_from_positions(positions, drift=np.zeros_like(positions), resamples=300)
    one = settled(0.62, rng)
    onset = load_reference("inner_annulus_onset")
    checks = compare_inner_annulus([(800.0, two, {"reynolds_number": 800.0, "size_ratio": 0.11}),
                                    (300.0, one, {"reynolds_number": 300.0, "size_ratio": 0.11})], onset)
    applied = [(c["group"], c["label"], c["agrees"]) for c in checks if c["applies"]]
    assert applied == [(800.0, "Matas et al. 2004 (experiment)", True), (800.0, "Pazouki & Negrut (LL SPH)", True),
                       (300.0, "Matas et al. 2004 (experiment)", True), (300.0, "Pazouki & Negrut (LL SPH)", True)]
    drifting = equilibrium_from_positions(positions, drift=np.full_like(positions, 0.05), resamples=300)
    checks = compare_inner_annulus([(60.0, drifting, {"reynolds_number": 60.0, "size_ratio": 0.1})], onset)
    assert checks and all(c["inner_annulus_found"] and c["agrees"] is None and not c["settled"] for c in checks)
    assert all("drift" in c["not_settled_because"] for c in checks)


def _pan_glowinski():
    reference = load_reference("pan_glowinski_2002_cylinder_trajectory")
    table = reference.table.sort_values("travel_over_w")
    return reference, table["travel_over_w"].to_numpy(), table["y_over_w"].to_numpy()


def _cylinder_campaign(tmp_path, releases):
    """Cylinders (a/w = 0.125, channel Re 102.24) in a channel of w = 2 mm, one a run: ``releases`` maps a y/w
    offset function of travel x/w and a travel reached to each run."""
    from analysis import collect

    from .synthetic import run_dataset, write_campaign

    width = 2e-3
    runs = []
    for i, (path, reached) in enumerate(releases):
        along = np.linspace(0.0, reached, 120)
        runs.append({"dataset": run_dataset(np.linspace(0.0, 1.0, 120), path(along)[:, None],
                                            (along * width)[:, None], domain="channel", width=width,
                                            body_radius=0.125 * width, reynolds=102.24, shapes="cylinder",
                                            motions="free", seed=i),
                     "parameters": {"placement.lateral_position": float(path(along[:1])[0])}})
    return collect(write_campaign(tmp_path, runs, parameters=["placement.lateral_position"]))


def test_trajectory_on_the_reference_differs_by_nothing_and_a_shifted_one_by_its_shift(tmp_path):
    """A cylinder that follows Pan & Glowinski's digitised path exactly compares with differences of
    0 over the whole curve; one released 0.005 higher that keeps the offset differs by +0.005 at
    every point (+1.8% of the plateau 0.2723 at the end); one released from the mirror image 0.6
    is compared mirrored; one released at 0.16 is not compared with it."""
    from analysis import compare_trajectory

    reference, x_ref, y_ref = _pan_glowinski()
    on_path = lambda x: np.interp(x, x_ref, y_ref)  # noqa: E731
    ds = _cylinder_campaign(tmp_path, [(on_path, x_ref[-1]), (lambda x: on_path(x) + 0.005, x_ref[-1]),
                                       (lambda x: 1.0 - on_path(x), x_ref[-1]), (lambda x: 0.16 + 0 * x, x_ref[-1])])
    compared, unmatched = compare_trajectory(ds, reference)
    assert not unmatched and len(compared) == 3
    exact, shifted, mirrored = sorted(compared, key=lambda c: (c.mirrored, c.release))
    assert not exact.mirrored and exact.covered == pytest.approx(1.0) and exact.points == len(x_ref)
    assert exact.rms_difference < 1e-3 and abs(exact.last_difference) < 1e-3
    assert shifted.rms_difference == pytest.approx(0.005, abs=5e-4)
    assert shifted.last_difference == pytest.approx(0.005, abs=5e-4)
    assert shifted.last_relative_difference == pytest.approx(0.005 / y_ref[-1], rel=0.1)
    assert mirrored.mirrored and mirrored.release == pytest.approx(0.4) and mirrored.rms_difference < 1e-3


def test_a_short_run_is_compared_only_as_far_as_it_went(tmp_path):
    from analysis import compare_trajectory

    reference, x_ref, y_ref = _pan_glowinski()
    ds = _cylinder_campaign(tmp_path, [(lambda x: np.interp(x, x_ref, y_ref) - 0.005, x_ref[-1] / 2)])
    [c], _ = compare_trajectory(ds, reference)
    assert c.points == int((x_ref <= x_ref[-1] / 2).sum()) and c.covered == pytest.approx(0.5, abs=0.02)
    assert c.last_abscissa <= x_ref[-1] / 2 and c.last_difference == pytest.approx(-0.005, abs=5e-4)


def test_no_body_at_the_trajectory_start_or_the_wrong_domain_is_reported(tmp_path):
    from analysis import compare_trajectory

    reference, x_ref, _ = _pan_glowinski()
    ds = _cylinder_campaign(tmp_path, [(lambda x: 0.16 + 0 * x, x_ref[-1])])
    compared, [missed] = compare_trajectory(ds, reference)
    assert not compared and "no free body released within 0.01 of 0.4" in missed["reason"]
    pipe = ds.assign_attrs(domain_kind="pipe")
    assert "it gives y_over_w, the runs r_over_R" in compare_trajectory(pipe, reference)[1][0]["reason"]


def test_a_held_body_at_the_trajectory_start_is_not_compared(tmp_path):
    """A cylinder held at y/w = 0.4 keeps its position: it has no trajectory to compare."""
    from analysis import collect, compare_trajectory

    from .synthetic import held_run, write_campaign

    reference, _, _ = _pan_glowinski()
    ds = collect(write_campaign(tmp_path, [{"dataset": held_run(np.linspace(0, 1, 50), [0.4], np.zeros((50, 1)),
                                                                 domain="channel", shapes="cylinder", depth=1e-3,
                                                                 width=2e-3, body_radius=2.5e-4, reynolds=102.24),
                                            "parameters": {}}]))
    compared, [missed] = compare_trajectory(ds, reference)
    assert not compared and "no free body" in missed["reason"]


def test_a_settled_annulus_is_tested_while_bodies_released_across_it_still_drift():
    """Half the runs' spheres have settled at 0.67 (no drift), the others are still rising from 0.3
    (drift 0.07): the comparison with Segre & Silberberg's 0.6 is of the settled annulus, a test it
    fails; the group as a whole has not settled, so it claims no inner annulus."""
    rng = np.random.default_rng(3)
    positions = planted(rng, 40, [(0.42, 0.5), (0.67, 0.5)], spread=0.005)
    drift = np.where(positions < 0.55, 0.07, 0.0)
    eq = equilibrium_from_positions(positions, drift=drift, resamples=300)
    assert [round(a.position, 2) for a in eq.annuli] == [0.42, 0.67]
    assert not eq.settled()[0] and not eq.annulus_settled(0)[0] and eq.annulus_settled(1) == (True, "")
    [hit], _ = compare_equilibrium(eq, load_reference("segre_silberberg_equilibrium"),
                                   {"reynolds_number": 60.0, "size_ratio": 0.1}, "pipe")
    assert (hit.annulus, hit.settled, hit.inside) == (1, True, False)
    assert hit.difference == pytest.approx(0.07, abs=0.005)
    checks = compare_inner_annulus([(60.0, eq, {"reynolds_number": 60.0, "size_ratio": 0.1})],
                                   load_reference("inner_annulus_onset"))
    assert checks and all(c["agrees"] is None for c in checks)
