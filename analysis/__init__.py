"""Collects runs into xarray datasets and computes distributions, bootstrap bands and equilibria.

Reads datasets only (docs/data-format.md); never imports ``solver``.
"""

from .collect import collect, read_manifest, write_collection
from .compare import compare_distribution, compare_equilibrium, compare_inner_annulus, run_conditions
from .distributions import band_width_curve, distribution_from_positions, radial_distribution
from .annuli import find_annuli
from .equilibrium import (Annulus, Equilibrium, equilibrium, equilibrium_by_parameter, equilibrium_from_positions,
                          late_time_positions)
from .reference import Reference, load_reference, load_references, shipped_references
from .settings import AnalysisSettings, settings_from_table

__all__ = [
    "AnalysisSettings", "Annulus", "Equilibrium", "Reference", "band_width_curve", "collect", "compare_distribution",
    "compare_equilibrium", "compare_inner_annulus", "distribution_from_positions", "equilibrium", "equilibrium_by_parameter",
    "equilibrium_from_positions", "find_annuli", "late_time_positions", "load_reference", "load_references",
    "radial_distribution", "read_manifest", "run_conditions", "settings_from_table", "shipped_references",
    "write_collection",
]
