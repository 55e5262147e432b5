"""Layout and scaling of the QP's decision vector.

Physical decision vector::

    x_phys = [ v_dot (nv) | f_1 (3) ... f_k (3) | tau (n_tau) ]
              [m/s^2, rad/s^2]  [N] world frame    [N m] / [N]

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
        contacts: names of the active contacts (one 3D force each), in order.
        n_tau: number of torque variables (actuated joints).
        accel_scale: [m/s^2] unit of the v_dot variables.
        force_scale: [N] unit of the force variables.
        torque_scale: [N m] unit of the torque variables.
    """

    nv: int
    contacts: tuple[str, ...]
    n_tau: int
    accel_scale: float
    force_scale: float
    torque_scale: float
    scale: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        scale = np.empty(self.n)
        scale[self.vdot] = self.accel_scale
        scale[self.nv:self.nv + 3 * len(self.contacts)] = self.force_scale
        scale[self.tau] = self.torque_scale
        scale.setflags(write=False)
        object.__setattr__(self, "scale", scale)

    @property
    def n(self) -> int:
        """Size of the decision vector."""
        return self.nv + 3 * len(self.contacts) + self.n_tau

    @property
    def n_forces(self) -> int:
        """Number of force variables (3 per contact)."""
        return 3 * len(self.contacts)

    @property
    def vdot(self) -> slice:
        """Slice of v_dot."""
        return slice(0, self.nv)

    def force(self, index: int) -> slice:
        """Slice of the force of contact number ``index``."""
        start = self.nv + 3 * index
        return slice(start, start + 3)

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
                self.torque_scale)
