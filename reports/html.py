"""One self-contained HTML page from a report's metrics and PNG figures (embedded as data URIs).

Every number on the page is formatted by ``number`` from ``metrics.json``'s values, and numeric
table cells carry class "num", so the page and the metrics can be checked against each other.
"""

from __future__ import annotations

import base64
import html
import json

from .metrics import MOTION_VALUES

CSS = """
body { font-family: Georgia, 'DejaVu Serif', serif; max-width: 1150px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.25em; border-bottom: 1px solid #ccc;
     margin-top: 1.8em; } h3 { font-size: 1.05em; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.88em; display: block; max-width: 100%;
        overflow-x: auto; }
th, td { border: 1px solid #ddd; padding: 0.25em 0.55em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.88em; color: #444; margin-top: 0.3em; }
.muted { color: #666; font-size: 0.9em; } .yes { color: #176f2c; } .no { color: #a12020; }
code { background: #f6f6f6; padding: 0 0.2em; }
"""

CAPTIONS = {
    "trajectories": "Lateral position of each body (up to 60 drawn) against dimensionless time (a) and axial travel "
                    "(b), coloured by release position. Dashed lines: reference stable positions whose conditions "
                    "match the runs; open markers: reference trajectories.",
    "distributions": "Distribution of bodies at each section: bodies per unit cross-section area, normalised so that "
                     "a uniform suspension over the whole section gives 1 (top), and relative to the same runs' "
                     "distribution at t = 0 as in the paper's Fig. 9 (bottom). Shaded: cluster-bootstrap band "
                     "(runs resampled). Dashed: t = 0. Markers: reference curves.",
    "band_width": "Mean width of the density band against the number of runs used (random subsets). Bands narrow "
                  "about as n^-1/2: halving them takes four times the runs.",
    "stable_position": "Stable position(s) against the swept parameter, with bootstrap bands; open squares: the "
                       "inner annulus where one is found. References as labelled.",
    "velocity_profile": "Mean axial velocity over V in lateral bins (dots) against the analytic laminar profile "
                        "(lines) at several times.",
    "lift_profile": "Lift coefficient of bodies held at a lateral position (moving freely along the flow) against "
                    "that position, one series per motion; error bars: batch-means intervals, lines: the mean over "
                    "replicas. Diamonds on the zero line: sign changes, filled and with their Monte Carlo interval "
                    "where stable (outward inside, inward outside), open where unstable. Dashed: reference stable "
                    "positions whose conditions match the runs.",
}


def number(value, digits: int = 4) -> str:
    """How the page prints a number from the metrics: 4 significant digits, integers whole, None as a dash."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return html.escape(str(value))


class Raw(str):
    """Markup made here (formatted numbers, coloured yes/no) that a table cell takes unescaped."""


def _interval(value, low, high) -> Raw:
    return Raw(f"{number(value)} [{number(low)}, {number(high)}]")


def _cell(cell, numeric: bool) -> str:
    if isinstance(cell, Raw):
        return cell
    if numeric or isinstance(cell, float):
        return number(cell)
    return "–" if cell is None else html.escape(str(cell))


def _table(header: list[str] | None, rows: list[list], numeric: set[int] = frozenset()) -> str:
    """A table; cells in the ``numeric`` columns are numbers printed by ``number`` (class "num")."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header or [])
    body = ["<tr>" + "".join(f'<td class="num">{_cell(c, True)}</td>' if i in numeric else f"<td>{_cell(c, False)}</td>"
                             for i, c in enumerate(row)) + "</tr>" for row in rows]
    return f"<table>{f'<tr>{head}</tr>' if head else ''}{''.join(body)}</table>"


def _yes_no(value) -> Raw:
    if value is None:
        return Raw('<span class="muted">n/a</span>')
    return Raw('<span class="yes">yes</span>' if value else '<span class="no">no</span>')


def _figure(name: str, image: bytes) -> str:
    data = base64.b64encode(image).decode("ascii")
    return (f'<figure id="figure-{name}"><img alt="{name}" src="data:image/png;base64,{data}">'
            f"<figcaption><b>{name.replace('_', ' ').capitalize()}.</b> {html.escape(CAPTIONS[name])}</figcaption></figure>")


def _equilibrium_rows(label, equilibrium: dict) -> list[list]:
    rows = []
    for i, annulus in enumerate(equilibrium["annuli"]):
        rows.append([label, f"{i + 1} of {len(equilibrium['annuli'])}",
                     _interval(annulus["position"], annulus["position_low"], annulus["position_high"]),
                     _interval(annulus["fraction"], annulus["fraction_low"], annulus["fraction_high"]),
                     annulus["spread"], annulus["bodies"], annulus["runs"]])
    rows.append([label, "between annuli", Raw("–"), equilibrium["between"], None, None, None])
    return rows


def _equilibrium_section(metrics: dict) -> str:
    eq = metrics["equilibrium"]
    lateral = metrics["domain"]["lateral"]
    first = eq["all_runs"]
    parts = [f"<h2>Stable positions</h2><p>Late-time position: each body's mean {lateral} over the last "
             f"{number(first['window'])} of its run; annuli from a Gaussian mixture over a uniform background "
             f"(number by BIC); {number(first['confidence'] * 100)}% bands from the "
             f"{'BCa' if first['method'] == 'bca' else first['method']} cluster bootstrap over runs. Median drift of a body across the averaging window: "
             f'<span class="num">{number(first["median_drift"])}</span> (a large drift means the runs have not '
             "settled).</p>"]
    rows = [] if eq["groups"] else _equilibrium_rows(
        Raw(f"all runs ({number(first['bodies'])} bodies, {number(first['runs'])} runs)"), first)
    for group in eq["groups"]:
        rows += _equilibrium_rows(Raw(f"{html.escape(str(eq['parameter']))} = {number(group['value'])} "
                                      f"({number(group['bodies'])} bodies, {number(group['runs'])} runs)"), group)
    parts.append(_table(["runs", "annulus", f"position {lateral} [band]", "fraction of bodies [band]", "spread (std)",
                         "bodies", "runs"], rows, numeric={2, 3, 4, 5, 6}))
    return "".join(parts)


class Sources:
    """Numbers sources in order of first citation, for short "[n]" cells and a list under the tables."""

    def __init__(self):
        self.cited: list[str] = []

    def cite(self, source: str) -> Raw:
        if source not in self.cited:
            self.cited.append(source)
        return Raw(f"[{self.cited.index(source) + 1}]")

    def listing(self) -> str:
        items = "".join(f"<li>{html.escape(source)}</li>" for source in self.cited)
        return f'<p class="muted">Sources:</p><ol class="muted">{items}</ol>' if self.cited else ""


def _named(comparison: dict) -> Raw:
    """A reference's label with its data set's name under it."""
    return Raw(f"{html.escape(comparison['label'])}<br><span class='muted'>{html.escape(comparison['reference'])}</span>")


def _settled(comparison: dict) -> Raw:
    """yes, or no with the reason."""
    if comparison.get("settled", True):
        return _yes_no(True)
    return Raw(f"{_yes_no(False)}<br><span class='muted'>{html.escape(comparison['not_settled_because'])}</span>")


def _comparison_section(metrics: dict) -> str:
    comparisons = metrics["comparisons"]
    sources = Sources()
    parts = ["<h2>Comparisons with reference data</h2>"]
    if comparisons["equilibrium"]:
        rows = [[c["group"], _named(c), sources.cite(c["source"]), c["figure_or_table"], c["reference_value"],
                 _interval(c["simulated"], c["low"], c["high"]),
                 _interval(c["difference"], c["difference_low"], c["difference_high"]),
                 c["relative_difference"], c["difference_over_half_width"], _yes_no(c["mirrored"]),
                 _yes_no(c["inside"]), _settled(c)]
                for c in comparisons["equilibrium"]]
        parts.append("<h3>Stable position</h3><p>A comparison tests an equilibrium only where the bodies on the "
                     "annulus compared have settled; where they have not, the late-time positions are where the "
                     "runs stopped. The "
                     "difference is given relative to the reference value and over the half width (pipe radius, "
                     "half the channel width), the paper's measure in its Table 2. In a channel, runs that found no "
                     "stable position on a reference's side of the centreline are compared with it mirrored "
                     "(1 - y/w; the flow is symmetric about the centreline).</p>" + _table(
            ["runs", "reference", "source", "figure/table", "value", "simulated [band]",
             "simulated - reference [band]", "difference / value", "difference / half width", "mirrored", "in band", "settled"],
            rows,
            numeric={4, 5, 6, 7, 8}))
    if comparisons["distribution"]:
        rows = [[c["group"], c["section_label"], _named(c), sources.cite(c["source"]), c["figure_or_table"],
                 c["normalisation"], _interval(c["distance"], c["low"], c["high"]), c["bins_used"]]
                for c in comparisons["distribution"]]
        parts.append("<h3>Distributions</h3><p>Total variation distance between bin probabilities (0: same shape, "
                     "1: disjoint); sampling noise biases it above 0, so its band need not hold 0 even for a "
                     "perfect match.</p>"
                     + _table(["runs", "section", "reference", "source", "figure/table", "normalisation",
                               "distance [band]", "bins"], rows, numeric={6, 7}))
    applied = [c for c in comparisons["inner_annulus"] if c["applies"]]
    if applied:
        rows = [[c["group"], _named(c), sources.cite(c["source"]), c["figure_or_table"], c["reynolds_number"],
                 c["onset_reynolds_number"], _yes_no(c["inner_annulus_expected"]), _yes_no(c["inner_annulus_found"]),
                 _yes_no(c["agrees"]), _settled(c)] for c in applied]
        parts.append("<h3>Inner annulus</h3><p>Tested only where the bodies have settled: bodies still migrating "
                     "from both sides stand apart as two groups too.</p>"
                     + _table(["runs", "reference", "source", "figure/table", "Re", "onset Re", "expected", "found",
                               "agrees", "settled"], rows, numeric={4, 5}))
    trajectories = comparisons.get("trajectory", [])
    if trajectories:
        rows = [[c["run_id"], c["body"], _named(c), sources.cite(c["source"]), c["figure_or_table"], c["release"],
                 _yes_no(c["mirrored"]), c["reached"], c["covered"], c["points"], c["rms_difference"],
                 c["max_difference"], c["last_abscissa"], c["last_reference"], c["last_difference"],
                 c["last_relative_difference"]]
                for c in trajectories]
        axis = trajectories[0]["abscissa"]
        parts.append(f"<h3>Trajectories</h3><p>Each body released at a reference trajectory's start against that "
                     f"trajectory at the reference's points the run reached along {html.escape(axis)} (simulated "
                     "minus reference; in a channel a body released at the mirror image is compared mirrored). "
                     "Covered: the share of the reference's span the run reached.</p>" + _table(
            ["run", "body", "reference", "source", "figure/table", "release", "mirrored", f"reached {axis}", "covered",
             "points", "RMS difference", "largest difference", f"last {axis}", "reference there", "difference there",
             "relative"], rows, numeric={5, 7, 8, 9, 10, 11, 12, 13, 14, 15}))
    for shown in comparisons["shown_in_figures"]:
        marks = ", ".join(sources.cite(source) for source in shown["sources"])
        parts.append(f"<p>{html.escape(shown['reference'])} {marks} is drawn in the {html.escape(shown['where'])}.</p>")
    parts.append(sources.listing())
    if comparisons["unmatched"]:
        reasons = sorted({(u["reference"], u["reason"]) for u in comparisons["unmatched"]})
        items = "".join(f"<li>{html.escape(ref)}: {html.escape(reason)}</li>" for ref, reason in reasons)
        parts.append(f'<h3>Not compared</h3><p class="muted">Reference rows whose conditions the runs do not meet:</p>'
                     f'<ul class="muted">{items}</ul>')
    if not (comparisons["equilibrium"] or comparisons["distribution"] or applied or trajectories
            or comparisons["shown_in_figures"]):
        parts.insert(1, '<p class="muted">No reference data set applies to these runs.</p>')
    return "".join(parts)


def _distribution_section(metrics: dict, images: dict[str, bytes]) -> str:
    dist = metrics["distributions"]
    grouped = dist["parameter"] is not None
    rows = [[g["value"] if grouped else "all runs", s["label"], s["bodies"], s["runs"]]
            for g in dist["groups"] for s in g["sections"]]
    parts = ["<h2>Radial distributions</h2>", f"<p>{html.escape(dist['normalisation'])}; "
             f"{len(dist['bins']['centre'])} bins of equal width.</p>",
             _table([dist["parameter"] or "runs", "section", "bodies", "runs"], rows, numeric={2, 3})]
    if "distributions" in images:
        parts.append(_figure("distributions", images["distributions"]))
    rows, header = [], None
    for group in metrics["band_width"]["groups"]:
        header = header or [dist["parameter"] or "runs", "section"] + [f"{n} runs" for n in group["runs"]]
        rows += [[group["value"] if grouped else "all runs", s["label"]] + s["mean_width"] for s in group["sections"]]
    parts.append("<h3>Is the campaign big enough?</h3><p>Mean width of the density band when only n of the runs "
                 "are used (random subsets).</p>"
                 + _table(header, rows, numeric=set(range(2, len(header)))))
    if "band_width" in images:
        parts.append(_figure("band_width", images["band_width"]))
    return "".join(parts)


def _lift_section(metrics: dict, images: dict[str, bytes]) -> str:
    lift = metrics["lift"]
    lateral = lift["lateral"]
    parts = [f"<h2>Lift profile</h2><p>Bodies held at their {lateral} move freely along the flow; the force across "
             f"it is the inertial lift, {html.escape(lift['normalisation'])}, &gt; 0 away from the axis or centreline. "
             f"Each body's mean over the last {number(lift['window'])} of its run, with a "
             f"{number(lift['confidence'] * 100)}% batch-means interval ({number(lift['batches'])} contiguous "
             "batches, Student's t: successive samples are correlated). A stable position lies where the lift "
             "changes sign from + inside to − outside (linear interpolation between neighbouring positions, "
             "replicas averaged); its interval is from Monte Carlo draws of the two bracketing means.</p>"]
    if "lift_profile" in images:
        parts.append(_figure("lift_profile", images["lift_profile"]))
    scale = lateral[-1]
    rows = [[c["motion"], c["reynolds_number"], c["size_ratio"], _interval(c["position"], c["position_low"],
             c["position_high"]), c["interpolation_error"], _yes_no(c["stable"]), c["slope"]] for c in lift["crossings"]]
    parts.append("<h3>Sign changes</h3><p>One profile per motion, Reynolds number and size ratio. The interval is "
                 "the sampling error's; the interpolation error is how far the linear crossing lies from the zero of "
                 "a parabola through the bracket and a neighbouring position.</p>"
                 + (_table(["motion", "Re", f"a/{scale}", f"{lateral} [interval]", "interpolation error", "stable",
                            f"slope dc_L/du, u the distance from the {'axis' if scale == 'R' else 'centreline'}"],
                           rows, numeric={1, 2, 3, 4, 6})
                    if rows else '<p class="muted">The lift does not change sign between the held positions.</p>'))
    rows = [[r["run_id"], r["body"], r["motion"], r["reynolds_number"], r["position"],
             _interval(r["lift"], r["lift_low"], r["lift_high"]), r["lift_drift"], r["samples"]] for r in lift["profile"]]
    parts.append("<h3>Held bodies</h3><p>Drift: mean c_L of the window's second half minus its first (settled when "
                 "small against the interval).</p>"
                 + _table(["run", "body", "motion", "Re", lateral, "c_L [interval]", "drift", "samples"], rows,
                          numeric={1, 3, 4, 5, 6, 7}))
    return "".join(parts)


#: A report lists the slip and spin of each body up to this many bodies, and only the medians per motion beyond.
MOTION_ROWS = 24


def _motion_section(metrics: dict) -> str:
    m = metrics["motion"]
    lateral = metrics["domain"]["lateral"]
    values = MOTION_VALUES
    header = [lateral, "Re_s", "slip", "slip by Faxén", "spin", "spin in simple shear"]
    parts = [f"<h2>Slip and spin</h2><p>Each moving body against the undisturbed flow at its centre: the run's "
             f"laminar profile, scaled to the flow rate it measured, at the centre's {lateral}; means over the last "
             f"{number(m['window'])} of its run: slip, its x-velocity over the fluid's there; spin, its angular "
             "velocity along half the local vorticity over half the vorticity (1: it turns with the fluid, 0: it does "
             "not turn); Re_s = s a&sup2; &rho; / &mu;, s the local shear rate. Yardsticks for a free sphere: Faxén's "
             "law U = u + (a&sup2;/6) &nabla;&sup2;u (Stokes flow) and the spin in an unbounded simple shear at small "
             "Re_s, 1 &minus; 0.108 Re_s<sup>3/2</sup> (Meibohm et al. 2016, Phys. Rev. Fluids 1, 084203); neither "
             "holds walls or the profile's curvature (<code>analysis.motion</code>).</p>",
             "<h3>Medians per motion</h3>"
             + _table(["motion", "shape", "bodies"] + header,
                      [[g["motion"], g["shape"], g["bodies"]] + [g[v] for v in values] for g in m["groups"]],
                      numeric=set(range(2, 9)))]
    if len(m["bodies"]) <= MOTION_ROWS:
        parts.append("<h3>Bodies</h3>" + _table(["run", "body", "motion", "shape"] + header,
                                                 [[b["run_id"], b["body"], b["motion"], b["shape"]] + [b[v] for v in values]
                                                  for b in m["bodies"]], numeric={1} | set(range(4, 10))))
    else:
        parts.append(f'<p class="muted">{len(m["bodies"])} bodies: each one\'s in metrics.json.</p>')
    return "".join(parts)


def _provenance_section(metrics: dict) -> str:
    p = metrics["provenance"]
    rows = [["campaign file", p["campaign_file"] or "–"], ["campaign file sha256", p["campaign_file_sha256"] or "–"],
            ["campaign directory", p["campaign_dir"]], ["scale", p["scale"]],
            ["devices", ", ".join(f"{k} ({v} runs)" for k, v in p["devices"].items())],
            ["hosts", ", ".join(f"{k} ({v} runs)" for k, v in p["hosts"].items())],
            ["pinch git commits of the runs", ", ".join(p["git_commits"])],
            ["run package versions", "; ".join(f"{k} ({v} runs)" for k, v in p["run_versions"].items())],
            ["report package versions", ", ".join(f"{k} {v}" for k, v in p["report_versions"].items())],
            ["generated", p["generated"]],
            ["run data", "data/ beside this page (no checkpoints): pinch report data -o . rebuilds the report"]]
    counts = _table(["runs expected", "collected", "failed", "not finished", "GPU-hours", "CPU-hours"],
                    [[p["runs_expected"], p["runs_collected"], p["runs_failed"], p["runs_missing"], p["gpu_hours"],
                      p["cpu_hours"]]], numeric={0, 1, 2, 3, 4, 5})
    parts = ["<h2>Provenance</h2>", counts, _table(None, rows)]
    if p["failed_runs"]:
        parts.append("<h3>Failed runs</h3>" + _table(["run", "error"], [[k, v or "–"] for k, v in p["failed_runs"].items()]))
    if p.get("in_progress_runs"):
        parts.append(f'<p class="muted">In progress (samples to their last checkpoint): '
                     f'{html.escape(", ".join(p["in_progress_runs"]))}</p>')
    if p.get("diverged_runs"):
        parts.append(f'<p class="muted">Diverged, collected up to the divergence (their errors above): '
                     f'{html.escape(", ".join(p["diverged_runs"]))}</p>')
    if p["missing_runs"]:
        parts.append(f'<p class="muted">Not finished: {html.escape(", ".join(p["missing_runs"]))}</p>')
    return "".join(parts)


DEFINITIONS = """<h2>Definitions</h2><ul>
<li>Lateral position r/R (pipe, R its radius) or y/w (channel, w the wall gap).</li>
<li>L = (a/R)(a v &rho;/&mu;)(l/R), v = (a/R)&sup2; V: the paper's dimensionless distance from the inlet (&sect;3.4);
l a body's unwrapped axial travel, a its volume-equivalent radius, V the mean velocity. A body is counted at a section
where its travel first reaches it (linear interpolation between samples).</li>
<li>t* = t V / D with D = 2R for a pipe (the length of Re = &rho; V D / &mu;), t* = t V / w for a channel (paper &sect;4.6).</li>
<li>Bands: cluster bootstrap with the run as the resampling unit (bodies of one run are not independent), through
<code>scipy.stats.bootstrap</code>. With few runs the bands run slightly narrow: in synthetic tests a 95% band covered the
truth 92% of the time at 20 runs, 94% at 40&ndash;80.</li>
</ul>"""


def render(metrics: dict, images: dict[str, bytes]) -> str:
    """The report page: summary, notes, figures, tables, provenance, definitions and the metrics as JSON."""
    p = metrics["provenance"]
    title = f"pinch report: {p['campaign']}"
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
             f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>",
             f"<p>{html.escape(p['description'] or '')}</p>",
             _table(["domain", "scale", "runs collected", "of", "bodies", "Re", "dx [m]", "markers per run"],
                    [[metrics["domain"]["kind"], p["scale"] or "none", p["runs_collected"], p["runs_expected"],
                      metrics["domain"]["bodies"],
                      Raw(", ".join(number(r) for r in metrics["domain"]["reynolds_numbers"])),
                      Raw(", ".join(number(r) for r in metrics["domain"].get("spacings", []))),
                      Raw(", ".join(number(r) for r in metrics["domain"].get("markers_per_run", [])))]],
                    numeric={2, 3, 4, 5, 6, 7})]
    if metrics["notes"]:
        parts.append("<ul class='muted'>" + "".join(f"<li>{html.escape(n)}</li>" for n in metrics["notes"]) + "</ul>")
    if "trajectories" in images:
        parts.append("<h2>Trajectories</h2>" + _figure("trajectories", images["trajectories"]))
    if "lift" in metrics:
        parts.append(_lift_section(metrics, images))
    if "motion" in metrics:
        parts.append(_motion_section(metrics))
    if "distributions" in metrics:
        parts.append(_distribution_section(metrics, images))
        parts.append(_equilibrium_section(metrics))
        if "stable_position" in images:
            parts.append(_figure("stable_position", images["stable_position"]))
        parts.append(_comparison_section(metrics))
    if "velocity_profile" in images or metrics["velocity_profile"]:
        parts.append("<h2>Velocity profiles</h2>")
        if "velocity_profile" in images:
            parts.append(_figure("velocity_profile", images["velocity_profile"]))
        if metrics["velocity_profile"]:
            rows = [[group["value"], group["runs"], group["median_relative_l2_error"], group["max_relative_l2_error"],
                     group["median_flow_rate_ratio"], group.get("median_drive_ratio", float("nan"))]
                    for group in metrics["velocity_profile"]["groups"]]
            parts.append("<p>Relative L2 difference from the analytic laminar profile at each run's last sample; "
                         "the flow rate over the laminar one there (the bulk velocity over V where the run sampled "
                         "it; below 1 where bodies obstruct a flow driven by a fixed body force, 1 where the flow "
                         "rate is held); and the driving acceleration over the run's second half over the starting "
                         "one (1 under a fixed force; per run in metrics.json).</p>"
                         + _table([metrics["settings"]["parameter_used"] or "runs", "runs", "median L2", "max L2",
                                   "median flow-rate ratio", "median drive ratio"], rows, numeric={1, 2, 3, 4, 5}))
    if metrics.get("references"):
        rows = [[r["name"], r["kind"], "; ".join(r["sources"])] for r in metrics["references"]]
        parts.append("<h2>Reference data used</h2>" + _table(["data set", "kind", "sources"], rows)
                     + '<p class="muted">Digitised Segre&ndash;Silberberg distributions and Matas r_eq(Re) curves are '
                       "not shipped (not found in machine-readable form); add your own CSV as docs/reference-data.md "
                       "describes and pass it to the report.</p>")
    parts += [_provenance_section(metrics), DEFINITIONS,
              "<h2>Settings</h2>" + _table(["key", "value"], [[k, json.dumps(v)] for k, v in metrics["settings"].items()]),
              "</body></html>"]
    return "\n".join(parts)
