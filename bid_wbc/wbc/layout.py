"""Layout and scaling of the QP's decision vector.

Physical decision vector::

    x_phys = [ v_dot (nv) | f_1 (3 p_1) ... f_k (3 p_k) | tau (n_tau) ]
              [m/s^2, rad/s^2]  [N] world frame          [N m] / [N]

Contact ``i`` has ``p_i`` force points (``contact_points``; 1 for a point foot or a massless leg,
4 for a flat foot with contacts at its sole corners), each with one 3D world-frame force.

The QP is solved in normalised variables ``x = x_phys / scale`` with accelerations in units of
``accel_scale`` (g), forces in units of ``force_scale`` (the body weight m g) and torques in
units of ``torque_scale`` (m g * 1 m), so that every entry is O(1) for any robot size and the
solver's absolute tolerance is a relative accuracy of the forces.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class VariableLayout:
    """Where each quantity sits in the decision vector, and its scale.

    Attributes:
        nv: number of generalised accelerations.
        contacts: names of the active contacts, in order.
        n_tau: number of torque variables (actuated joints).
        accel_scale: [m/s^2] unit of the v_dot variables.
        force_scale: [N] unit of the force variables.
        torque_scale: [N m] unit of the torque variables.
        contact_points: number of force points (one 3D force each) of every contact; None
            means one point per contact.
    """

    nv: int
    contacts: tuple[str, ...]
    n_tau: int
    accel_scale: float
    force_scale: float
    torque_scale: float
    contact_points: tuple[int, ...] | None = None
    scale: np.ndarray = field(init=False, repr=False)
    _starts: tuple[int, ...] = field(init=False, repr=False)
    _n_forces: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        points = self.contact_points
        if points is None:
            points = (1,) * len(self.contacts)
        if len(points) != len(self.contacts) or any(p < 1 for p in points):
            raise ValueError(f"contact_points = {points!r}: one count >= 1 per contact "
                             f"{self.contacts!r}")
        object.__setattr__(self, "contact_points", tuple(int(p) for p in points))
        object.__setattr__(self, "_n_forces", 3 * sum(self.contact_points))
        starts, start = [], self.nv
        for p in points:
            starts.append(start)
            start += 3 * p
        object.__setattr__(self, "_starts", tuple(starts))
        scale = np.empty(self.n)
        scale[self.vdot] = self.accel_scale
        scale[self.forces] = self.force_scale
        scale[self.tau] = self.torque_scale
        scale.setflags(write=False)
        object.__setattr__(self, "scale", scale)

    @property
    def n(self) -> int:
        """Size of the decision vector."""
        return self.nv + self.n_forces + self.n_tau

    @property
    def n_forces(self) -> int:
        """Number of force variables (3 per force point)."""
        return self._n_forces

    @property
    def vdot(self) -> slice:
        """Slice of v_dot."""
        return slice(0, self.nv)

    def force(self, index: int) -> slice:
        """Slice of the forces of contact number ``index`` (3 per force point)."""
        start = self._starts[index]
        return slice(start, start + 3 * self.contact_points[index])

    @property
    def forces(self) -> slice:
        """Slice of all contact forces."""
        return slice(self.nv, self.nv + self.n_forces)

    @property
    def tau(self) -> slice:
        """Slice of the joint torques."""
        start = self.nv + self.n_forces
        return slice(start, start + self.n_tau)

    def to_physical(self, x: np.ndarray) -> np.ndarray:
        """Physical decision vector (SI units) from the normalised one."""
        return np.asarray(x) * self.scale

    def key(self) -> tuple:
        """Hashable identity of the layout (dimensions and scales)."""
        return (self.nv, self.contacts, self.n_tau, self.accel_scale, self.force_scale,
                self.torque_scale, self.contact_points)
