"""pinch's physics: weakly compressible SPH in periodic pipes and channels, as NVIDIA Warp kernels.

``SimulationConfig`` describes a run (SI units); ``Simulation(config, device).run()`` returns its
observables as an ``xarray.Dataset``. This package knows nothing of campaigns.
"""

import warp as _wp

# Warp's start-up banner and per-module load lines are noise in a long campaign; warnings remain.
_wp.config.log_level = _wp.LOG_WARNING

from .config import (
    BodyConfig,
    BoxDomain,
    ChannelDomain,
    DuctDomain,
    FluidConfig,
    HealthConfig,
    PipeDomain,
    SimulationConfig,
    TimeConfig,
    continuation_key,
)
from .checkpoint import CheckpointMismatch
from .dimensionless import body_force_for_reynolds, laminar_max_velocity, laminar_mean_velocity, reynolds_number
from .simulation import (BatchedSimulation, Simulation, SimulationDiverged, StoppedAtDeadline, batch_key,
                         checkpoint_datasets, checkpoint_progress)

__all__ = [
    "BodyConfig", "BoxDomain", "ChannelDomain", "DuctDomain", "FluidConfig", "HealthConfig", "PipeDomain",
    "SimulationConfig", "TimeConfig", "Simulation", "SimulationDiverged", "StoppedAtDeadline", "BatchedSimulation",
    "batch_key", "continuation_key",
    "CheckpointMismatch", "checkpoint_datasets", "checkpoint_progress",
    "body_force_for_reynolds", "laminar_max_velocity", "laminar_mean_velocity", "reynolds_number",
]
