"""The driving acceleration of each replica: the config's body force, or one that holds the flow rate.

A fixed body force f drives an empty channel or pipe at the laminar mean velocity V that sets
Re and t*; a body in the way slows the flow (the cylinder of cylinder_2d runs 8-9% below V) and
with it the Reynolds number the run actually has. With ``hold_flow_rate`` the force is adjusted
every step so that the bulk velocity stays at V (kernels.driving), as in a flow driven at a given
flow rate (a syringe pump; a simulation with a prescribed inflow).
"""

from __future__ import annotations

import numpy as np
import warp as wp

from .checkpoint import assign_arrays
from .config import SimulationConfig
from .dimensionless import laminar_mean_velocity
from .kernels import driving as dk
from .kernels import reduction

#: What a checkpoint keeps of the driving (the rest is rebuilt each step).
CHECKPOINT_STATE = ("body_force", "history")
#: Columns of the per-replica history of kernels.driving.update_drive; checkpoints written before
#: its last two (the accelerations set for the two steps before) have the first four.
HISTORY_COLUMNS = 6


def bulk_velocity(fluid_mass: np.ndarray, fluid_velocity_x: np.ndarray, displaced_mass: np.ndarray,
                  body_velocity_x: np.ndarray) -> float:
    """Mean axial velocity of fluid and bodies, weighted by the fluid markers' masses [kg] and
    the masses of fluid the bodies displace [kg] [m/s]: the flow rate over the cross-section
    (kernels.driving reduces the same on the device)."""
    momentum = np.sum(np.asarray(fluid_mass, np.float64) * fluid_velocity_x) + np.sum(
        np.asarray(displaced_mass, np.float64) * body_velocity_x)
    return float(momentum / (np.sum(fluid_mass, dtype=np.float64) + np.sum(displaced_mass, dtype=np.float64)))


class Driving:
    """f of Eq. 5 for each of ``replicas`` runs of ``config`` on ``device``, in ``body_force`` [m/s^2].

    Without ``config.hold_flow_rate`` it stays the config's body force. With it, ``update`` sets
    its x-component at the start of every step from the bulk velocity, towards the laminar mean
    velocity V of the config's body force, and the force the driving pressure gradient puts on
    every body with it.
    """

    def __init__(self, config: SimulationConfig, replicas: int, device):
        self.device = device
        self.hold = config.hold_flow_rate
        self.body_force = wp.array(np.tile(np.asarray(config.body_force, np.float32), (replicas, 1)),
                                   dtype=wp.vec3, device=device)
        target = laminar_mean_velocity(config.domain, config.fluid, config.body_force) if self.hold else 0.0
        history = np.zeros((replicas, HISTORY_COLUMNS))
        history[:, [1, 4, 5]] = config.body_force[0]
        self.history = wp.array(history, dtype=wp.float64, device=device)
        self._target = wp.array(np.full(replicas, target), dtype=wp.float64, device=device)
        self._momentum = reduction.SlotSums(replicas, 2, device)

    def update(self, markers, bodies, time_step: wp.array, weights: wp.array, active: wp.array) -> None:
        """Sets the driving acceleration of the step of time_step[0] [s] about to be taken from the
        state of ``markers`` and ``bodies`` (a BodySystem or None), for a scheme that weights the
        rates of this step and the two before by ``weights``; nothing without hold_flow_rate."""
        if not self.hold:
            return
        self._momentum.reset()
        wp.launch(dk.add_fluid_momentum, dim=markers.count, device=self.device,
                  inputs=[markers.kind, markers.replica, markers.v, markers.mass, self._momentum.partial])
        if bodies:
            wp.launch(dk.add_body_momentum, dim=bodies.count, device=self.device,
                      inputs=[bodies.replica, bodies.volume, bodies.fluid_density, bodies.velocity,
                              self._momentum.partial])
        wp.launch(dk.update_drive, dim=self.history.shape[0], device=self.device,
                  inputs=[self._momentum.total(), self._target, time_step, weights, active, self.history, self.body_force])
        if bodies:
            wp.launch(dk.drive_bodies, dim=bodies.count, device=self.device,
                      inputs=[bodies.replica, bodies.volume, bodies.fluid_density, self.body_force,
                              bodies.drive_force])

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        """Takes the state ``CHECKPOINT_STATE`` names from a checkpoint's ``arrays``; a history of
        four columns (written before the last two) had set the acceleration it applied, so that
        stands for the two steps before too."""
        history = arrays["history"]
        if history.shape[1] == 4:
            history = np.concatenate([history, history[:, [1, 1]]], axis=1)
        assign_arrays(self, CHECKPOINT_STATE, {**arrays, "history": history})

    def acceleration(self) -> np.ndarray:
        """The x-component of f in use, per replica [m/s^2]."""
        return self.body_force.numpy()[:, 0].astype(np.float64)
