"""A campaign expanded into runs: replica seeds, resolved configs, run ids and the manifest.

Replica k's seed is ``SeedSequence(campaign.seed).spawn(replicas)[k].generate_state(1)[0]``, the
same at every sweep point (common random numbers: sweep points differ only by the swept values).
A run's id is the first 10 hex digits of the sha256 of its resolved config's canonical JSON
(``SimulationConfig.to_json(sort_keys=True)``, seed included).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from solver.config import SimulationConfig

from .resolve import resolve
from .schema import Campaign
from .tables import CampaignError

ID_LENGTH = 10


@dataclass(frozen=True)
class Run:
    """One simulation of a campaign: its id, replica index, seed, swept values and config."""

    id: str
    replica: int
    seed: int
    parameters: dict[str, Any]
    config: SimulationConfig

    def manifest_entry(self) -> dict[str, Any]:
        return {"id": self.id, "replica": self.replica, "seed": self.seed, "parameters": dict(self.parameters)}


def replica_seeds(seed: int, replicas: int) -> list[int]:
    """One seed per replica from ``SeedSequence(seed).spawn`` (the first k do not depend on ``replicas``)."""
    return [int(child.generate_state(1)[0]) for child in np.random.SeedSequence(seed).spawn(replicas)]


def run_id(config: SimulationConfig) -> str:
    """Short hash of the canonical resolved config."""
    return hashlib.sha256(config.to_json(sort_keys=True).encode("utf-8")).hexdigest()[:ID_LENGTH]


def expand(campaign: Campaign) -> list[Run]:
    """Every run of ``campaign``: sweep points in file order, replicas within each point."""
    seeds = replica_seeds(campaign.seed, campaign.replicas)
    runs, seen = [], {}
    for point in campaign.points:
        for replica, seed in enumerate(seeds):
            config = resolve(campaign, point, seed)
            run = Run(id=run_id(config), replica=replica, seed=seed, parameters=point.parameters, config=config)
            if run.id in seen:
                raise CampaignError(campaign.file, "sweep",
                                    f"two runs resolve to the same config (id {run.id}): {seen[run.id]} and "
                                    f"{run.parameters or 'the base'}, replica {replica}; a swept value changes nothing")
            seen[run.id] = run.parameters or "the base"
            runs.append(run)
    return runs


def manifest(campaign: Campaign, runs: list[Run]) -> dict[str, Any]:
    """manifest.json's content (docs/data-format.md)."""
    return {
        "campaign": campaign.name,
        "description": campaign.description,
        "scale": campaign.scale,
        "seed": campaign.seed,
        "parameters": list(campaign.parameters),
        "analysis": campaign.analysis,
        "runs": [run.manifest_entry() for run in runs],
    }
