"""Collects runs into xarray datasets and computes distributions, bootstrap bands, equilibria, lift profiles and the
bodies' slip and spin.

Reads datasets only (docs/data-format.md); never imports ``solver``.
"""

from .collect import collect, read_manifest, write_collection
from .compare import (TrajectoryComparison, compare_distribution, compare_equilibrium, compare_inner_annulus,
                      compare_trajectory, run_conditions)
from .distributions import band_width_curve, distribution_from_positions, radial_distribution
from .annuli import find_annuli
from .equilibrium import (Annulus, Equilibrium, equilibrium, equilibrium_by_parameter, equilibrium_from_positions,
                          late_time_positions)
from .lift import (LiftCrossing, batch_means_interval, has_held_bodies, held_mask, lateral_force, lift_case_keys,
                   lift_cases, lift_equilibria, lift_profile, outward_direction, without_held_bodies)
from .motion import inertial_spin_ratio, motion_summary, profile_at, relative_motion, undisturbed_flow
from .reference import Reference, load_reference, load_references, shipped_references
from .settings import AnalysisSettings, settings_from_table

__all__ = [
    "AnalysisSettings", "Annulus", "Equilibrium", "LiftCrossing", "Reference", "band_width_curve", "batch_means_interval",
    "TrajectoryComparison", "collect", "compare_distribution", "compare_equilibrium", "compare_inner_annulus",
    "compare_trajectory", "distribution_from_positions",
    "equilibrium", "equilibrium_by_parameter", "equilibrium_from_positions", "find_annuli",
    "has_held_bodies", "inertial_spin_ratio", "motion_summary", "profile_at", "relative_motion", "undisturbed_flow",
    "held_mask", "late_time_positions", "lateral_force", "lift_case_keys", "lift_cases", "lift_equilibria", "lift_profile",
    "load_reference", "load_references", "outward_direction", "radial_distribution", "read_manifest", "run_conditions",
    "settings_from_table", "shipped_references", "without_held_bodies", "write_collection",
]
