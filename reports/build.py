"""``build_report``: a campaign directory into report.html (figures embedded), figures/*.png and metrics.json."""

from __future__ import annotations

import json
from pathlib import Path

from analysis import collect, load_references, read_manifest, settings_from_table, shipped_references
from analysis.compare import LATERAL_COLUMN
from analysis.reference import load_reference

from . import figures, html
from .metrics import analyse, has_bodies, to_metrics
from .provenance import keep_run_data, provenance


def default_references(domain_kind: str) -> list[str]:
    """The shipped data sets that speak about this kind of domain (used when the campaign names none)."""
    column = LATERAL_COLUMN.get(domain_kind)
    names = []
    for name in shipped_references():
        reference = load_reference(name)
        if reference.lateral == column or (reference.kind == "inner_annulus_onset" and domain_kind == "pipe"):
            names.append(name)
    return names


def build_report(campaign_dir, out_dir, *, references=None, in_progress: bool = False,
                 diverged: bool = False) -> Path:
    """Analyse a campaign and write ``out_dir``/report.html, ``out_dir``/figures/*.png, ``out_dir``/metrics.json
    and ``out_dir``/data/, the run data it was built from (``keep_run_data``; ``pinch report
    OUT_DIR/data -o OUT_DIR`` rebuilds the report from it).

    Settings come from the campaign's ``[analysis]`` table (manifest.json, docs/data-format.md), with
    defaults where absent. ``references`` (names of shipped data sets or paths to CSVs in the schema of
    docs/reference-data.md) are compared besides those the campaign names; with neither, the shipped
    sets for the campaign's domain are used (none for a campaign without bodies). ``in_progress``:
    the runs in progress enter with their samples so far (``analysis.collect``), named in a note;
    ``diverged``: so do the runs that diverged, with their samples up to the divergence.
    Returns the path of report.html.
    """
    campaign_dir, out_dir = Path(campaign_dir), Path(out_dir)
    settings = settings_from_table(read_manifest(campaign_dir).get("analysis"))
    collection = collect(campaign_dir, in_progress=in_progress, diverged=diverged)
    names = list(settings.reference) + [str(r) for r in references or []]
    if not names and has_bodies(collection):
        names = default_references(collection.attrs["domain_kind"])
    chosen = load_references(names)
    results = analyse(collection, settings, chosen)

    (out_dir / "figures").mkdir(parents=True, exist_ok=True)
    drawn = [(name, figures.FIGURES[name]) for name in results.figures]
    if "distributions" in results.figures:
        drawn.append(("band_width", figures.band_width))
    images, files = {}, {}
    for name, function in drawn:
        image = figures.png(figures.draw(function, results))
        path = out_dir / "figures" / f"{name}.png"
        path.write_bytes(image)
        images[name], files[name] = image, str(path.relative_to(out_dir))

    metrics = to_metrics(results, provenance(campaign_dir, collection), files)
    metrics["references"] = [{"name": r.name, "path": str(r.path), "kind": r.kind, "sources": r.sources()}
                             for r in chosen]
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=1, allow_nan=False))
    report = out_dir / "report.html"
    report.write_text(html.render(metrics, images), encoding="utf-8")
    keep_run_data(campaign_dir, out_dir / "data")
    return report
