"""What a neighbour list reused across steps would cost in memory, against the 200 B/marker target.

Issue 6 asks for a neighbour list with a skin, reused across steps, if it wins. The solver stores
no list: each pair loop tests the ~270 candidates of its cell stencil into 32-bit masks held in a
register (solver.kernels.neighbours), and the whole solver holds 187 B/marker on the GPU
(SOLVER_MEMORY, reports/benchmarks/throughput_h200_455cf29.json). A list of int32 neighbour indices, the form
GPU SPH codes keep when they reuse one, needs 4 B per neighbour within the support times (1 +
skin): this script counts those neighbours in a case's initial markers (exactly, with a k-d tree
over the periodic box; no solver, no GPU) and prints the list's bytes per marker, both the mean
(a compacted list with offsets, 4 B more) and the fixed row of the fullest marker (what a GPU
list with one row per marker allocates). Counted for the markers that run a pair loop: every
fluid marker and every boundary marker (the boundary extrapolation).

    python benchmarks/neighbour_list_memory.py --out neighbour_list_memory.json
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

#: The memory target of issue 6 [B per marker], neighbour structures included.
MEMORY_TARGET = 200.0
#: The throughput benchmark whose GPU bytes per marker (Segre-Silberberg case) the list is added to.
SOLVER_MEMORY = Path(__file__).resolve().parent.parent / "reports" / "benchmarks" / "throughput_h200_455cf29.json"
#: Bytes per neighbour index (int32).
INDEX_BYTES = 4


def neighbour_counts(positions: np.ndarray, origin: np.ndarray, extent: np.ndarray, periodic, radius: float,
                     sample: np.ndarray) -> np.ndarray:
    """Neighbours (itself excluded) within ``radius`` [m] of each marker in ``sample`` (indices),
    the box periodic along the axes ``periodic`` marks (extent [m] from origin [m])."""
    shifted = positions - origin
    # a non-periodic axis gets a box far larger than any distance, which cKDTree treats as open
    box = np.where(periodic, extent, 10.0 * (np.ptp(shifted, axis=0) + radius) + 1.0)
    shifted = np.where(periodic, np.mod(shifted, box), shifted)
    tree = cKDTree(shifted, boxsize=box)
    return tree.query_ball_point(shifted[sample], radius, return_length=True) - 1


def solver_bytes_per_marker() -> float:
    """The solver's GPU memory per marker [B], as SOLVER_MEMORY measured it on the Segre-Silberberg channel."""
    results = json.loads(SOLVER_MEMORY.read_text())["results"]
    return float(next(r["gpu_bytes_per_marker"] for r in results if r["case"] == "segre_silberberg"))


def list_memory(config, skins, sample_size: int = 20000, seed: int = 0) -> dict:
    """The neighbour counts and list bytes per marker of ``config``'s initial markers for each skin
    (a fraction of the kernel support)."""
    from solver.geometry import build_markers

    markers = build_markers(config)
    rng = np.random.default_rng(seed)
    sample = rng.choice(markers.count, min(sample_size, markers.count), replace=False)
    solver_bytes = solver_bytes_per_marker()
    rows = []
    for skin in skins:
        counts = neighbour_counts(markers.positions, markers.origin, markers.extent, np.asarray(markers.periodic),
                                  config.kernel_support * (1.0 + skin), sample)
        mean_bytes = INDEX_BYTES * (counts.mean() + 1)  # the indices and one offset a marker
        row_bytes = INDEX_BYTES * counts.max()
        rows.append(dict(skin=skin, neighbours_mean=float(counts.mean()), neighbours_max=int(counts.max()),
                         compact_list_bytes_per_marker=float(mean_bytes), row_list_bytes_per_marker=float(row_bytes),
                         total_with_solver_bytes_per_marker=float(solver_bytes + mean_bytes)))
    return dict(markers=int(markers.count), sampled=int(len(sample)), spacing_m=config.spacing,
                kernel_support_m=config.kernel_support, skins=rows)


def table(result: dict) -> str:
    lines = [f"{result['case']}: {result['markers']} markers ({result['sampled']} sampled), support "
             f"{result['kernel_support_m'] / result['spacing_m']:.2f} dx",
             "skin  neighbours (mean / max)  int32 list B/marker (compact / row)  solver + compact list"]
    for r in result["skins"]:
        lines.append(f"{r['skin']:4.2f}  {r['neighbours_mean']:8.1f} / {r['neighbours_max']:4d}        "
                     f"{r['compact_list_bytes_per_marker']:8.0f} / {r['row_list_bytes_per_marker']:4.0f}"
                     f"                  {r['total_with_solver_bytes_per_marker']:6.0f} (target {MEMORY_TARGET:.0f})")
    return "\n".join(lines)


def main(argv=None) -> int:
    from benchmarks.throughput import configs_of

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", default="segre_silberberg,pipe:1e6",
                        help="comma-separated throughput.py cases (default segre_silberberg,pipe:1e6)")
    parser.add_argument("--skins", default="0,0.05,0.1,0.2", help="skins as fractions of the kernel support")
    parser.add_argument("--sample", type=int, default=20000, help="markers sampled per case")
    parser.add_argument("--out", help="JSON file for the results")
    args = parser.parse_args(argv)
    skins = [float(s) for s in args.skins.split(",")]
    results = []
    for case in args.cases.split(","):
        (config, *_) = configs_of(case)
        result = dict(case=case) | list_memory(config, skins, args.sample)
        print(table(result))
        results.append(result)
    if args.out:
        Path(args.out).write_text(json.dumps(dict(
            benchmark="neighbour_list_memory", measured=datetime.now(timezone.utc).isoformat(timespec="seconds"),
            script="benchmarks/neighbour_list_memory.py", memory_target_bytes_per_marker=MEMORY_TARGET,
            solver_bytes_per_marker=solver_bytes_per_marker(), results=results), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
