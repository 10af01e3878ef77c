"""Marker arrays on the device: the integrated state, its cell-sorted order, and per-step scratch."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import warp as wp

from .geometry import MarkerSet
from .kernels.neighbours import gather

#: Attributes that follow a marker when the arrays are reordered by cell.
SORTED_FIELDS = ("x", "v", "rho", "mass", "kind", "replica", "marker_id", "surface_normal", "surface_depth")

#: The sorted fields that travel inside a packed record (x and mass in position_mass, v and rho in
#: velocity_density), and those gathered one by one.
PACKED_SORTED_FIELDS = ("x", "mass", "v", "rho")
SEPARATE_SORTED_FIELDS = tuple(name for name in SORTED_FIELDS if name not in PACKED_SORTED_FIELDS)

#: What a checkpoint keeps: the sorted fields and the pressure, which a sample taken on resuming,
#: before any step, reports. Everything else is rewritten by the next step before it is read
#: (checkpoints are written just after a health check, which reads dv/dt).
CHECKPOINT_FIELDS = SORTED_FIELDS + ("pressure",)


def record_part(records: wp.array, dtype) -> wp.array:
    """A strided view of packed vec4 ``records``: their first three floats (dtype vec3) or their
    fourth (dtype float); it shares their memory, which ``records`` keeps alive."""
    offset = 0 if dtype == wp.vec3 else 12
    view = wp.array(ptr=records.ptr + offset, dtype=dtype, shape=records.shape, strides=(16,), device=records.device)
    view._ref = records  # Warp keeps an array's owner alive through _ref
    return view


@dataclass
class DeviceMarkers:
    """Structure-of-arrays marker storage.

    x [m], v [m/s], rho [kg/m^3], mass [kg], kind, replica (the run of a batch the marker belongs
    to), marker_id (the index in the initial MarkerSet),
    and for boundary markers surface_normal (into the fluid) and surface_depth (behind the
    surface) [m]: the persistent state, kept sorted by cell. pressure [Pa] and p / rho^2 [Pa m^6/kg^2], boundary_accel
    [m/s^2] and a BCE marker's boundary_omega (its body's angular velocity) [rad/s] are set for every force evaluation; x0, v0, rho0 hold the state at the
    start of the step (for the midpoint rule; None otherwise); transport_velocity (XSPH, Eq. 10), drho_dt, dv_dt are the stage's rates.
    scratch: one spare array per element type (vec3, float, int32) for reordering and for kernels
    that must not write their input in place (one each rather than one per field: 40 bytes a marker
    less, at the cost of a copy per field and sort).

    Three pairs of them share a packed record of four floats, which the pair loops read in one
    load (kernels.loads): position_mass (x, mass), velocity_density (v, rho) and
    transport_pressure (transport_velocity, p / rho^2). x, mass, v, rho, transport_velocity and
    pressure_over_rho2 are strided views of those records, so every other kernel reads and
    writes them as before, and the packing costs no memory.
    """

    x: wp.array
    v: wp.array
    rho: wp.array
    mass: wp.array
    kind: wp.array
    replica: wp.array
    marker_id: wp.array
    surface_normal: wp.array
    surface_depth: wp.array
    pressure: wp.array
    pressure_over_rho2: wp.array
    boundary_accel: wp.array
    boundary_omega: wp.array
    x0: wp.array
    v0: wp.array
    rho0: wp.array
    transport_velocity: wp.array
    drho_dt: wp.array
    dv_dt: wp.array
    scratch: dict
    position_mass: wp.array
    velocity_density: wp.array
    transport_pressure: wp.array

    @classmethod
    def from_markers(cls, m: MarkerSet, density: float, device, replica: np.ndarray | None = None,
                     start_state: bool = True) -> "DeviceMarkers":
        """The device copy of ``m``; ``replica``: each marker's replica (default: all 0);
        start_state: whether to allocate x0, v0, rho0 (a one-step scheme needs none: None)."""
        n = m.count
        replica = np.zeros(n, dtype=np.int32) if replica is None else np.asarray(replica, dtype=np.int32)

        def vec(a):
            return wp.array(np.asarray(a, dtype=np.float32), dtype=wp.vec3, device=device)

        def zeros(dtype):
            return wp.zeros(n, dtype=dtype, device=device)

        position_mass = wp.array(np.column_stack([m.positions, m.masses]).astype(np.float32), dtype=wp.vec4,
                                 device=device)
        velocity_density = wp.array(np.column_stack([m.velocities, np.full(n, density)]).astype(np.float32),
                                    dtype=wp.vec4, device=device)
        transport_pressure = zeros(wp.vec4)
        state = dict(
            x=record_part(position_mass, wp.vec3),
            v=record_part(velocity_density, wp.vec3),
            rho=record_part(velocity_density, float),
            mass=record_part(position_mass, float),
            kind=wp.array(m.kinds.astype(np.int32), dtype=wp.int32, device=device),
            replica=wp.array(replica, dtype=wp.int32, device=device),
            marker_id=wp.array(np.arange(n, dtype=np.int32), dtype=wp.int32, device=device),
            surface_normal=vec(m.normals),
            surface_depth=wp.array(m.depths.astype(np.float32), dtype=float, device=device),
        )
        scratch = {dtype: wp.empty(n, dtype=dtype, device=device) for dtype in (wp.vec3, wp.float32, wp.int32)}
        return cls(
            **state,
            pressure=zeros(float),
            pressure_over_rho2=record_part(transport_pressure, float),
            boundary_accel=zeros(wp.vec3),
            boundary_omega=zeros(wp.vec3),
            x0=zeros(wp.vec3) if start_state else None,
            v0=zeros(wp.vec3) if start_state else None,
            rho0=zeros(float) if start_state else None,
            transport_velocity=record_part(transport_pressure, wp.vec3),
            drho_dt=zeros(float),
            dv_dt=zeros(wp.vec3),
            scratch=scratch,
            position_mass=position_mass,
            velocity_density=velocity_density,
            transport_pressure=transport_pressure,
        )

    @property
    def count(self) -> int:
        return self.x.shape[0]

    def reorder(self, order: wp.array, also=()) -> None:
        """Applies the permutation ``order`` to every sorted field and to the per-marker arrays
        ``also`` (an integrator's rate history), through the scratch of its type.

        The packed records position_mass and velocity_density move whole, one 16-byte load and
        store a marker and a contiguous copy back, instead of a strided gather and copy for each of
        their four parts. Their spare is transport_pressure: its parts (a stage's XSPH velocity and
        p / rho^2) are written by every rate evaluation before anything reads them, so between
        steps, where the sorts happen, they hold nothing that is needed.
        """
        for record in (self.position_mass, self.velocity_density):
            wp.launch(gather, dim=self.count, inputs=[record, order, self.transport_pressure], device=record.device)
            wp.copy(record, self.transport_pressure)
        for field in [getattr(self, name) for name in SEPARATE_SORTED_FIELDS] + list(also):
            spare = self.scratch[field.dtype]
            wp.launch(gather, dim=self.count, inputs=[field, order, spare], device=field.device)
            wp.copy(field, spare)

    def to_numpy(self, also: dict[str, wp.array] | None = None) -> dict[str, np.ndarray]:
        """Host copies of the persistent state and the pressure, in the initial marker order (by
        marker_id); the per-step scratch stays on the device. ``also``: further per-marker device
        arrays in the current (sorted) order, copied alongside under their names."""
        ids = self.marker_id.numpy()
        inverse = np.empty_like(ids)
        inverse[ids] = np.arange(len(ids))
        names = [name for name in SORTED_FIELDS if name != "marker_id"] + ["pressure"]
        arrays = {name: getattr(self, name) for name in names} | (also or {})
        return {name: array.numpy()[inverse] for name, array in arrays.items()}
