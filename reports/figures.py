"""Paper-style matplotlib figures of a report: trajectories, distributions with bands, band width, stable positions,
velocity profiles, lift profiles of held bodies.

Each function takes the report's ``Results`` and returns a ``matplotlib.figure.Figure`` (no pyplot,
so no global state); ``png`` renders one under the report style.
"""

from __future__ import annotations

import io

import numpy as np

from analysis import dimensionless
from analysis.compare import LATERAL_COLUMN, matches, run_conditions, trajectory_abscissa
from analysis.lift import REPLICA_TOLERANCE, lift_case_keys, lift_cases
from analysis.reference import lift_zero_crossing

STYLE = {
    "font.family": "DejaVu Serif", "mathtext.fontset": "dejavuserif", "font.size": 9, "axes.labelsize": 9,
    "axes.titlesize": 9, "legend.fontsize": 7, "legend.frameon": False, "xtick.direction": "in",
    "ytick.direction": "in", "xtick.top": True, "ytick.right": True, "axes.linewidth": 0.8, "lines.linewidth": 1.0,
    "xtick.major.width": 0.8, "ytick.major.width": 0.8, "savefig.dpi": 150, "savefig.bbox": "tight",
}
MAX_TRAJECTORIES = 60
PARAMETER_LABELS = {"reynolds": "Re", "size_ratio": "a/R", "distance_ratio": "d/a", "aspect_ratio": "aspect ratio",
                    "concentration": r"$\phi$", "volume_fraction": r"$\phi$"}
PARAMETER_COLUMNS = {"reynolds": "reynolds_number", "size_ratio": "size_ratio", "distance_ratio": "distance_ratio",
                     "aspect_ratio": "aspect_ratio", "concentration": "concentration", "volume_fraction": "concentration"}
#: Campaign keys (their last part) that sweep one of the run conditions above under another name.
PARAMETER_ALIASES = {"radius_ratio": "size_ratio", "length_in_body_radii": "distance_ratio"}
REFERENCE_STYLES = [dict(color="black", marker="o"), dict(color="tab:red", marker="s"),
                    dict(color="tab:green", marker="^"), dict(color="tab:purple", marker="D"),
                    dict(color="tab:brown", marker="v")]


def _figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def png(figure) -> bytes:
    """The figure as PNG bytes under the report style."""
    import matplotlib

    with matplotlib.rc_context(STYLE):
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png")
    return buffer.getvalue()


def draw(function, results):
    """Build a figure under the report style (fonts are fixed when artists are made)."""
    import matplotlib

    with matplotlib.rc_context(STYLE):
        return function(results)


def _lateral_axis_label(ds) -> str:
    return r"$r/R$" if dimensionless.domain_kind(ds) == "pipe" else r"$y/w$"


def _style_of(styles: dict, label: str) -> dict:
    """One marker and colour per reference label, the same in every panel."""
    return styles.setdefault(label, REFERENCE_STYLES[len(styles) % len(REFERENCE_STYLES)])


def _legend_below(figure, axes, columns: int = 3, extra: dict | None = None) -> None:
    """One legend under the panels, each label once, plus ``extra`` {label: handle}."""
    handles = dict(extra or {})
    for axis in np.ravel(axes):
        for handle, label in zip(*axis.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    if handles:
        figure.legend(list(handles.values()), list(handles), loc="outside lower center",
                      ncols=min(columns, len(handles)), fontsize=7)


def _equilibrium_references(results, conditions) -> list[tuple[str, float]]:
    """(label, value) of equilibrium reference rows that apply to the runs, for horizontal guide lines."""
    column = LATERAL_COLUMN.get(dimensionless.domain_kind(results.collection))
    lines = []
    for reference in results.references:
        if reference.kind != "equilibrium" or reference.lateral != column:
            continue
        for row in reference.table.to_dict("records"):
            if matches(row, conditions)[0]:
                lines.append((row["label"], float(row[column])))
    return lines


def _group_label(results, value) -> str:
    return "all runs" if results.parameter is None else f"{results.parameter} = {value:g}" \
        if isinstance(value, (int, float)) else f"{results.parameter} = {value}"


def _shown_groups(groups: list, most: int) -> list:
    """At most ``most`` groups, evenly spread and always the first and last."""
    if len(groups) <= most:
        return groups
    return [groups[i] for i in np.unique(np.linspace(0, len(groups) - 1, most).round().astype(int))]


def trajectories(results):
    """Lateral position against t* (a) and against axial travel (b) per group of runs, coloured by release position."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from .metrics import run_groups

    ds = results.collection
    kind = dimensionless.domain_kind(ds)
    column = LATERAL_COLUMN.get(kind)
    groups = _shown_groups(run_groups(ds, results.parameter), 4)
    figure = _figure(7.0, 0.6 + 2.3 * len(groups))
    axes = np.atleast_2d(figure.subplots(len(groups), 2, sharey=True, sharex="col", squeeze=False))
    colours = ScalarMappable(Normalize(0, 1), "viridis")
    styles: dict = {}
    for row, (value, runs) in enumerate(groups):
        group = ds.isel(run=runs)
        position = dimensionless.lateral_position(group)
        lateral = position.transpose("run", "body", "time").values
        travel = dimensionless.dimensionless_travel(group).transpose("run", "body", "time").values
        t_star = dimensionless.dimensionless_time(group).broadcast_like(position).transpose("run", "body", "time").values
        time_axis, travel_axis = axes[row]
        drawn = 0
        for r, b in np.argwhere(np.isfinite(lateral).any(axis=-1))[:MAX_TRAJECTORIES]:
            ok = np.isfinite(lateral[r, b])
            colour = colours.to_rgba(lateral[r, b][ok][0])
            time_axis.plot(t_star[r, b][ok], lateral[r, b][ok], color=colour, lw=0.7)
            travel_axis.plot(travel[r, b][ok], lateral[r, b][ok], color=colour, lw=0.7)
            drawn += 1
        for label, level in _equilibrium_references(results, run_conditions(group)):
            style = _style_of(styles, label)
            for axis in (time_axis, travel_axis):
                axis.axhline(level, color=style["color"], ls="--", lw=0.9, label=label)
        for reference in results.references:
            if reference.kind != "trajectory" or reference.lateral != column:
                continue
            x = trajectory_abscissa(reference, kind)
            if x is None or not matches(reference.table.iloc[0].to_dict(), run_conditions(group))[0]:
                continue
            axis = time_axis if x == "t_star" else travel_axis
            for label, curve in reference.table.groupby("label"):
                axis.plot(curve[x], curve[column], ls="none", ms=3.5, mfc="none", label=label,
                          **_style_of(styles, label))
        time_axis.set_ylabel(_lateral_axis_label(ds))
        time_axis.text(0.02, 0.96, f"({chr(97 + 2 * row)}) {_group_label(results, value)}: {drawn} of "
                       f"{int(group['body_count'].sum())} bodies, {group.sizes['run']} runs",
                       transform=time_axis.transAxes, va="top", fontsize=7.5)
        travel_axis.text(0.02, 0.96, f"({chr(98 + 2 * row)})", transform=travel_axis.transAxes, va="top", fontsize=7.5)
        for axis in (time_axis, travel_axis):
            axis.set_xlim(left=0)
            axis.set_ylim(0, 1)
    _legend_below(figure, axes)
    length = r"D" if kind == "pipe" else r"w"
    axes[-1, 0].set_xlabel(rf"$t^* = tV/{length}$")
    axes[-1, 1].set_xlabel(r"axial travel $x/R$" if kind == "pipe" else r"axial travel $x/w$")
    colorbar = figure.colorbar(colours, ax=axes[:, 1].tolist(), pad=0.02, shrink=0.9 if len(groups) > 1 else 1.0)
    colorbar.set_label(f"release {_lateral_axis_label(ds)}")
    return figure


def _reference_curves(results, distribution, section, relative: bool):
    """Reference distribution curves at one section: (label, x, density, first row) in the report's normalisation.

    An ``area_density`` curve is scaled so that it integrates to 1 over the cross-section
    (int f 2s ds for a pipe, int f ds for a channel), as the simulated density does.
    """
    column = LATERAL_COLUMN.get(distribution.attrs["domain_kind"])
    wanted = "relative_to_initial" if relative else "area_density"
    kind, value, t_star = (str(section["section_kind"].values), float(section["section_value"]),
                           float(section["section_t_star"]))
    at_column, at = ("L", value) if kind == "L" else ("t_star", t_star)
    curves = []
    for reference in results.references:
        if reference.kind != "distribution" or reference.lateral != column or at_column not in reference.table:
            continue
        rows = reference.table[(reference.table["normalisation"] == wanted)
                               & np.isclose(reference.table[at_column], at, rtol=1e-2, atol=1e-3)]
        for label, curve in rows.groupby("label"):
            curve = curve.sort_values(column)
            x, density = curve[column].to_numpy(), curve["density"].to_numpy()
            if not relative:
                weight = 2 * x if distribution.attrs["domain_kind"] == "pipe" else np.ones_like(x)
                integrand = density * weight
                mass = float(np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(x)))   # trapezoidal rule
                density = density / mass if mass > 0 else density
            curves.append((label, x, density, curve.iloc[0].to_dict()))
    return curves


GROUP_COLOURS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]


def distributions(results):
    """Per section: bodies per unit area (top) and relative to t = 0 (bottom) per group, bands shaded, references."""
    shown = _shown_groups(results.distributions, len(GROUP_COLOURS))
    first = shown[0][1]
    n = first.sizes["section"]
    figure = _figure(max(7.0, 1.75 * n), 4.6)
    axes = figure.subplots(2, n, sharex=True, squeeze=False)
    edges = np.append(first["bin_lower"].values, first["bin_upper"].values[-1])
    method = "BCa" if first.attrs["method"] == "bca" else first.attrs["method"]
    reference_styles = {}
    for colour, (value, dist, _) in zip(GROUP_COLOURS, shown):
        name = _group_label(results, value)
        for s in range(n):
            section = dist.isel(section=s)
            for row, (variable, relative) in enumerate((("density", False), ("relative", True))):
                axis = axes[row, s]
                value_, low, high = (section[variable + part].values for part in ("", "_low", "_high"))
                axis.fill_between(edges, np.append(low, low[-1]), np.append(high, high[-1]), step="post",
                                  color=colour, alpha=0.22, lw=0)
                axis.stairs(value_, edges, baseline=None, color=colour, lw=1.1, label=name)
                if colour == GROUP_COLOURS[0]:
                    for label, x, density, _ in _reference_curves(results, dist, section, relative):
                        axis.plot(x, density, ms=3, lw=0.7, label=label, **_style_of(reference_styles, label))
            if colour == GROUP_COLOURS[0]:
                axes[0, s].stairs(dist["initial_density"].values, edges, baseline=None, color="0.45", ls="--", lw=0.8,
                                  label="$t = 0$" + (f" ({name})" if len(shown) > 1 else ""))
                axes[1, s].axhline(1.0, color="0.4", ls=":", lw=0.8)
                bodies = ", ".join(str(int(d["bodies"].isel(section=s))) for _, d, _ in shown)
                axes[0, s].set_title(f"{section['section_label'].values}\nbodies: {bodies}")
    for s in range(n):
        for row in range(2):
            axes[row, s].set_xlim(0, 1)
            axes[row, s].set_ylim(bottom=0)
            axes[row, s].set_xticks([0, 0.5, 1], ["0", "0.5", "1"])
        axes[1, s].set_xlabel(_lateral_axis_label(results.collection))
    axes[0, 0].set_ylabel("bodies per unit area\n(uniform = 1)")
    axes[1, 0].set_ylabel("relative to $t = 0$")
    from matplotlib.patches import Patch

    band = {f"{first.attrs['confidence']:.0%} band ({method}, runs resampled)": Patch(color="0.5", alpha=0.3, lw=0)}
    _legend_below(figure, axes, columns=4, extra=band)
    return figure


def band_width(results):
    """Mean band width (averaged over sections) against the number of runs, log-log, with the n^(-1/2) guide."""
    figure = _figure(3.8, 2.9)
    axis = figure.subplots()
    last = []
    for colour, (value, _, curve) in zip(GROUP_COLOURS, _shown_groups(results.distributions, len(GROUP_COLOURS))):
        runs = curve["runs"].values
        widths = np.nanmean(curve.values, axis=0) if np.isfinite(curve.values).any() else curve.values[0]
        axis.loglog(runs, widths, marker="o", ms=3, color=colour, label=_group_label(results, value))
        if np.isfinite(widths[-1]) and len(runs) > 1:
            last.append((runs, widths[-1]))
    if last:
        runs, anchor = max(last, key=lambda item: item[0][-1])
        axis.loglog(runs, anchor * np.sqrt(runs[-1] / runs), color="0.3", ls="--", lw=0.8, label=r"$\propto n^{-1/2}$")
        axis.loglog([runs[-1], 4 * runs[-1]], [anchor, anchor / 2], color="0.3", ls=":", lw=0.8,
                    label="4x the runs: half the width")
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    ticks = results.distributions[0][2]["runs"].values
    axis.set_xticks(list(ticks) + ([4 * ticks[-1]] if last else []))
    axis.xaxis.set_major_formatter(ScalarFormatter())
    axis.xaxis.set_minor_formatter(NullFormatter())
    axis.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.yaxis.set_major_formatter(ScalarFormatter())
    axis.yaxis.set_minor_formatter(NullFormatter())
    axis.set_xlabel("runs used $n$")
    confidence = results.distributions[0][2].attrs["confidence"]
    axis.set_ylabel(f"mean {confidence:.0%} band width\nof the density (over bins, sections)")
    axis.legend(loc="lower left", fontsize=6.5)
    return figure


def _parameter_key(parameter: str) -> str | None:
    leaf = parameter.split(".")[-1].lower()
    if leaf in PARAMETER_ALIASES:
        return PARAMETER_ALIASES[leaf]
    return next((key for key in PARAMETER_COLUMNS if key in leaf), None)


def stable_position(results):
    """Stable position(s) with bands against the swept parameter; reference values, ranges and inner-annulus onsets."""
    ds = results.collection
    column = LATERAL_COLUMN.get(dimensionless.domain_kind(ds))
    key = _parameter_key(results.parameter)
    values = [value for value, _, _ in results.groups]
    numeric = all(isinstance(v, (int, float)) for v in values)
    x = np.array(values, float) if numeric else np.arange(len(values), dtype=float)
    figure = _figure(4.4, 3.6)
    axis = figure.subplots()
    for label, pick, marker, fill in (("outer annulus", -1, "o", "tab:blue"), ("inner annulus", 0, "s", "white")):
        points = [(position, equilibrium.annuli[pick]) for position, (_, equilibrium, _) in zip(x, results.groups)
                  if equilibrium.annuli and (pick == -1 or len(equilibrium.annuli) > 1)]
        if not points:
            continue
        xs = [p for p, _ in points]
        ys = np.array([a.position for _, a in points])
        # the band as computed, even where it misses its estimate (a bootstrap of very few runs can)
        axis.vlines(xs, [a.position_low for _, a in points], [a.position_high for _, a in points],
                    color="tab:blue", lw=0.9)
        axis.plot(xs, ys, marker, ms=4.5, mfc=fill, mec="tab:blue", label=f"simulation, {label}")
        for position, annulus in points:
            axis.annotate(f"{annulus.fraction:.0%}", (position, annulus.position), xytext=(5, -3),
                          textcoords="offset points", fontsize=6.5, color="tab:blue")
    styles: dict = {}
    reference_column = PARAMETER_COLUMNS.get(key)
    for reference in results.references if numeric else []:
        table = reference.table
        if reference.kind == "equilibrium" and reference.lateral == column and reference_column:
            if reference_column in table and table[reference_column].notna().any():
                for label, rows in table[table[reference_column].notna()].groupby("label"):
                    axis.plot(rows[reference_column], rows[column], ls="--", lw=0.7, ms=4, mfc="none",
                              label=f"{label} ({rows['figure_or_table'].iloc[0]})", **_style_of(styles, label))
            low, high = f"{reference_column}_min", f"{reference_column}_max"
            if low in table:
                for row in table[table[low].notna()].to_dict("records"):
                    axis.hlines(row[column], row[low], row[high], color=_style_of(styles, row["label"])["color"],
                                lw=3, alpha=0.45, label=f"{row['label']}, {PARAMETER_LABELS.get(key, key)} "
                                                         f"{row[low]:g}–{row[high]:g}")
        if reference.kind == "inner_annulus_onset" and key == "reynolds":
            for dashes, row in zip(((1, 1), (4, 2), (6, 2, 1, 2)), table.to_dict("records")):
                size = row.get("size_ratio", np.nan)
                where = f"a/R = {size:g}" if np.isfinite(size) else f"a/R {row['size_ratio_min']:g}–{row['size_ratio_max']:g}"
                axis.axvline(row["reynolds_number"], color=_style_of(styles, row["label"])["color"], lw=0.9,
                             dashes=dashes, label=f"inner annulus onset: {row['label']}, {where}")
    if numeric and len(x) > 1 and x.min() > 0 and x.max() / x.min() > 20:
        axis.set_xscale("log")
    if not numeric:
        axis.set_xticks(x, [str(v) for v in values])
    axis.set_xlabel(PARAMETER_LABELS.get(key, results.parameter) + (f"  ({results.parameter})" if key else ""))
    axis.set_ylabel(f"stable {_lateral_axis_label(ds)}")
    axis.set_ylim(0, 1)
    _legend_below(figure, [axis], columns=1)
    return figure


def velocity_profile(results):
    """Measured velocity profiles (dots) against the analytic laminar ones (lines) at several times, Fig. 3 style."""
    from .metrics import run_groups

    ds = results.collection
    runs = [int(members[0]) for _, members in _shown_groups(run_groups(ds, results.parameter), 4)]
    figure = _figure(3.4 * len(runs) if len(runs) > 1 else 3.8, 2.9)
    axes = np.atleast_1d(figure.subplots(1, len(runs), sharey=True, squeeze=False)[0])
    scale = np.broadcast_to(dimensionless.lateral_scale(ds).values, (ds.sizes["run"],))
    for axis, r in zip(axes, runs):
        run = ds.isel(run=r)
        sampled = np.flatnonzero(np.isfinite(run["velocity_profile"].values).any(axis=1))
        chosen = sampled[np.unique(np.linspace(0, len(sampled) - 1, min(5, len(sampled))).round().astype(int))]
        x = run["profile_coordinate"].values / scale[r]
        mean = float(run["mean_velocity"]) if "mean_velocity" in run.coords and float(run["mean_velocity"]) else 1.0
        t_star = dimensionless.dimensionless_time(ds).broadcast_like(ds["velocity_profile"]).isel(run=r, profile_bin=0).values
        colours = iter(["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"])
        for t in chosen:
            colour = next(colours)
            axis.plot(x, run["velocity_profile"].values[t] / mean, ls="none", marker="o", ms=2.8, color=colour,
                      label=f"$t^*$ = {t_star[t]:.3g}")
            if "analytic_velocity_profile" in run:
                axis.plot(x, run["analytic_velocity_profile"].values[t] / mean, color=colour, lw=0.9)
        axis.set_xlabel(_lateral_axis_label(ds))
        title = f"run {run['run_id'].values}"
        if results.parameter is not None:
            title += f", {results.parameter} = {run[results.parameter].values}"
        axis.set_title(title, fontsize=8)
        axis.set_xlim(0, 1)
    axes[0].set_ylabel(r"$u/V$ (dots: SPH, lines: analytic)")
    axes[0].legend(loc="best")
    return figure


MOTION_LABELS = {"lateral_held": "held, rotating freely", "lateral_held_no_rotation": "held, not rotating"}


def _reference_stable_positions(results, conditions) -> list[tuple[str, float]]:
    """(label, value) of the equilibrium rows and the lift-profile zero crossings that apply to the runs."""
    column = LATERAL_COLUMN.get(dimensionless.domain_kind(results.collection))
    lines = _equilibrium_references(results, conditions)
    for reference in results.references:
        if (reference.kind == "lift_profile" and reference.lateral == column
                and matches(reference.table.iloc[0].to_dict(), conditions)[0]):
            lines.append((f"{reference.table['label'].iloc[0]}, zero crossing", lift_zero_crossing(reference)))
    return lines


def _lift_label(ds, profile, scale: str) -> str:
    """The c_L definition of the profile's bodies (analysis.dimensionless.lift_coefficient); scale R or w."""
    held = ds["body_shape"].isel(run=profile["run"].reset_coords(drop=True), body=profile["body"].reset_coords(drop=True))
    if bool((held == "cylinder").all()):
        return rf"$c_L = F_L {scale}^2 / (\rho V^2 a^3 l)$"
    return rf"$c_L = F_L {scale}^2 / (\rho V^2 a^4)$"


def _case_label(case, several: bool, scale: str) -> str:
    """A lift case's legend label: its motion, and its Re and a/R (``scale`` R or w) where the profile has several."""
    motion, reynolds, size_ratio = case
    label = MOTION_LABELS.get(motion, motion)
    return label + (f", Re {reynolds:g}, a/{scale} {size_ratio:g}" if several else "")


def lift_profile(results):
    """Lift coefficient of held bodies against their lateral position per motion, with batch-means error bars,
    the replicas' means joined, the zero line, the sign changes (stable ones with their interval) and
    reference stable positions."""
    ds, profile = results.collection, results.lift
    figure = _figure(4.6, 3.6)
    axis = figure.subplots()
    axis.axhline(0.0, color="0.4", lw=0.8)
    cases = lift_cases(profile)
    keys = lift_case_keys(profile)
    colours = dict(zip(cases, GROUP_COLOURS))
    several = len({case[1:] for case in cases}) > 1
    scale = dimensionless.lateral_label(ds)[-1]
    for case in cases:
        rows = profile.isel(held=[i for i, key in enumerate(keys) if key == case])
        x, lift = rows["position"].values, rows["lift"].values
        errors = [lift - rows["lift_low"].values, rows["lift_high"].values - lift]
        axis.errorbar(x, lift, yerr=errors, fmt="o", ms=3.5, color=colours[case], capsize=2, lw=0.8,
                      label=_case_label(case, several, scale))
        distinct = np.unique(np.round(x[np.isfinite(x)] / REPLICA_TOLERANCE)) * REPLICA_TOLERANCE
        means = [np.nanmean(lift[np.abs(x - at) <= REPLICA_TOLERANCE]) for at in distinct]
        axis.plot(distinct, means, color=colours[case], lw=0.8)
    for crossing in results.lift_crossings:
        colour = colours[crossing.case()]
        label = _case_label(crossing.case(), several, scale)
        if crossing.stable:
            low, high = crossing.position_low, crossing.position_high
            spread = [[max(crossing.position - low, 0.0)], [max(high - crossing.position, 0.0)]] \
                if np.isfinite(low) and np.isfinite(high) else None
            axis.errorbar([crossing.position], [0.0], xerr=spread, fmt="D", ms=5, color=colour, capsize=3, lw=1.2,
                          zorder=3, label=f"stable crossing, {label}")
        else:
            axis.plot([crossing.position], [0.0], "D", ms=5, mfc="white", mec=colour, zorder=3,
                      label=f"unstable crossing, {label}")
    styles: dict = {}
    for label, level in _reference_stable_positions(results, run_conditions(ds)):
        axis.axvline(level, color=_style_of(styles, label)["color"], ls="--", lw=0.9, label=label)
    axis.set_xlim(0, 1)
    axis.set_xlabel(_lateral_axis_label(ds) + " (held)")
    axis.set_ylabel(_lift_label(ds, profile, scale) + "\n(> 0: away from the " +
                    ("axis)" if dimensionless.domain_kind(ds) == "pipe" else "centreline)"))
    _legend_below(figure, [axis], columns=2)
    return figure


FIGURES = {"trajectories": trajectories, "distributions": distributions, "stable_position": stable_position,
           "velocity_profile": velocity_profile, "lift_profile": lift_profile}
