"""Contact models of the whole-body QP: one 3D world-frame force per active contact.

* :class:`LegContact` - "massless_leg_point_foot" (the paper's robot): the stance foot is a world
  point; a massless leg between the foot and an attachment frame (the CoM body) transmits a force
  ``f`` acting on the attachment frame.  No kinematic constraint on the body; instead ``f`` is
  parallel to the leg: with ``u = (p_attach - p_foot) / |p_attach - p_foot|`` the two components
  of ``f`` orthogonal to ``u`` are zero, ``0 <= u.f <= max_force`` (pushes only, force limit) and
  ``|f_x|, |f_y| <= mu f_z`` (friction pyramid at the foot, flat ground, z up).  With all
  inequalities inactive the least-squares optimum of ``f`` is the projection (29) ``u u^T F``.
* :class:`PointContact` - "rigid_point_foot" (multibody robots): a frame that does not move in
  stance, ``J v_dot + Jdot v = 0``; ``0 <= f_z <= max_force`` and the friction pyramid.

The force is the force the ground (through the leg) applies on the robot, world frame [N].
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .layout import VariableLayout
from .state import WbcState

UNILATERAL = "unilateral"
FORCE_LIMIT = "force_limit"
FRICTION = "friction"
_MIN_LEG_LENGTH = 1e-9  # [m] below this the leg direction is undefined and the force is zero


class ContactRows(NamedTuple):
    """What one contact adds to the QP (physical units; the builder normalises).

    jacobian: (3, nv) J, the force enters the dynamics as J^T f.
    eq_vdot, eq_force, eq_rhs: equality rows ``eq_vdot v_dot + eq_force f = eq_rhs``.
    eq_unit: reference magnitude of the equality rows ([N] or [m/s^2]).
    in_force, in_lower, in_upper: inequality rows ``in_lower <= in_force f <= in_upper`` [N].
    in_groups: per inequality row, the (lower-bound group, upper-bound group) names, or None.
    """

    jacobian: np.ndarray
    eq_vdot: np.ndarray
    eq_force: np.ndarray
    eq_rhs: np.ndarray
    eq_unit: float
    in_force: np.ndarray
    in_lower: np.ndarray
    in_upper: np.ndarray
    in_groups: tuple


def _pyramid_rows(mu: float) -> np.ndarray:
    """Linearised friction pyramid ``[+-1, 0, -mu] f <= 0``, ``[0, +-1, -mu] f <= 0``."""
    return np.array([[1.0, 0.0, -mu], [-1.0, 0.0, -mu], [0.0, 1.0, -mu], [0.0, -1.0, -mu]])


class Contact:
    """Base class of a contact: one 3D force and the rows it adds to the QP.

    ``constant_inequalities``: the inequality matrix ``in_force`` never changes (its bounds may),
    so the QP builder writes it once.
    """

    name = "contact"
    constant_inequalities = False

    def compute(self, state: WbcState, layout: VariableLayout) -> ContactRows:
        """Rows of this tick (reads ``state``; does not run Pinocchio)."""
        raise NotImplementedError

    def frames(self) -> tuple[str, ...]:
        """Frames whose position and Jacobian the state must compute."""
        return ()

    def frames_with_derivatives(self) -> tuple[str, ...]:
        """Frames whose velocity and drift Jdot v the state must compute too."""
        return ()


class LegContact(Contact):
    """A massless leg from a world point foot to ``attachment`` (see the module docstring)."""

    def __init__(self, name: str, attachment: str, mu: float, max_force: float):
        self.name = name
        self.attachment = attachment
        self.mu = float(mu)
        self.max_force = float(max_force)
        self.foot = np.zeros(3)
        self.direction = np.array([0.0, 0.0, 1.0])  # u of the last compute()
        self.length = 0.0                           # |p_attach - p_foot| of the last compute() [m]
        self._upper = self.max_force
        self._inside_pyramid = True
        self._eq_vdot: np.ndarray | None = None
        self._eq_force = np.zeros((2, 3))
        self._eq_rhs = np.zeros(2)
        self._in_force = np.vstack([np.zeros((1, 3)), _pyramid_rows(self.mu)])
        self._in_lower = np.array([0.0, -np.inf, -np.inf, -np.inf, -np.inf])
        self._in_upper = np.array([self.max_force, 0.0, 0.0, 0.0, 0.0])
        self._groups = ((UNILATERAL, FORCE_LIMIT),) + ((None, FRICTION),) * 4

    def frames(self):
        return (self.attachment,)

    def set_foot(self, foot_pos: np.ndarray) -> None:
        """World position of the stance foot [m] (where it touched down)."""
        self.foot[:] = foot_pos

    def compute(self, state, layout):
        if self._eq_vdot is None or self._eq_vdot.shape[1] != layout.nv:
            self._eq_vdot = np.zeros((2, layout.nv))
        attach, foot = state.frame_position(self.attachment), self.foot
        leg_x, leg_y, leg_z = attach[0] - foot[0], attach[1] - foot[1], attach[2] - foot[2]
        self.length = length = math.sqrt(leg_x * leg_x + leg_y * leg_y + leg_z * leg_z)
        if length > _MIN_LEG_LENGTH:
            u_x, u_y, u_z = leg_x / length, leg_y / length, leg_z / length
            self._upper = self.max_force
        else:  # zero-length leg: no direction, no force
            u_x, u_y, u_z = 0.0, 0.0, 1.0
            self._upper = 0.0
        self._in_upper[0] = self._upper
        self._inside_pyramid = abs(u_x) <= self.mu * u_z and abs(u_y) <= self.mu * u_z
        u = self.direction
        u[0], u[1], u[2] = u_x, u_y, u_z
        # orthonormal complement (e1, e2) of u: f . e1 = f . e2 = 0 keeps f along the leg;
        # e1 = u x e_x (or u x e_y when u is near e_x), e2 = u x e1
        if abs(u_x) < 0.8:
            a, b, c = 0.0, u_z, -u_y
        else:
            a, b, c = -u_z, 0.0, u_x
        norm = math.sqrt(a * a + b * b + c * c)
        a, b, c = a / norm, b / norm, c / norm
        e = self._eq_force
        e[0, 0], e[0, 1], e[0, 2] = a, b, c
        e[1, 0], e[1, 1], e[1, 2] = u_y * c - u_z * b, u_z * a - u_x * c, u_x * b - u_y * a
        self._in_force[0] = u
        return ContactRows(state.frame_jacobian(self.attachment), self._eq_vdot, self._eq_force,
                           self._eq_rhs, layout.force_scale, self._in_force, self._in_lower,
                           self._in_upper, self._groups)

    def projection(self, f_leg_des: np.ndarray) -> np.ndarray:
        """Projection (29) ``u u^T F_leg,des`` with the direction of the last compute() [N]."""
        return self.direction * (self.direction @ f_leg_des)

    def polish(self, force: np.ndarray) -> np.ndarray:
        """The nearest force that meets this leg's constraints exactly: along u, in
        ``[0, max_force]``, zero outside the friction pyramid [N].  Applied to the QP's solution,
        it changes it by at most the solver tolerance."""
        return self.fallback_force(force)[0]

    def fallback_force(self, f_leg_des: np.ndarray) -> tuple[np.ndarray, set[str]]:
        """Force used when the QP fails, and the groups that clipped it: the projection (29)
        clipped to ``[0, max_force]`` along the leg, and zero when the leg lies outside the
        friction pyramid [N]."""
        if not self._inside_pyramid:
            return np.zeros(3), {FRICTION}
        u = self.direction
        push = float(u @ f_leg_des)
        if push < 0.0:
            return np.zeros(3), {UNILATERAL}
        if push > self._upper:
            return u * self._upper, {FORCE_LIMIT}
        return u * push, set()


class PointContact(Contact):
    """A rigid point contact at ``frame`` (multibody robots; see the module docstring)."""

    def __init__(self, name: str, frame: str, mu: float, max_force: float):
        self.name = name
        self.frame = frame
        self.mu = float(mu)
        self.max_force = float(max_force)
        self._eq_force = np.zeros((3, 3))
        self._in_force = np.vstack([[0.0, 0.0, 1.0], _pyramid_rows(self.mu)])
        self._in_lower = np.array([0.0, -np.inf, -np.inf, -np.inf, -np.inf])
        self._in_upper = np.array([self.max_force, 0.0, 0.0, 0.0, 0.0])
        self._groups = ((UNILATERAL, FORCE_LIMIT),) + ((None, FRICTION),) * 4

    def frames(self):
        return (self.frame,)

    def frames_with_derivatives(self):
        return (self.frame,)

    def compute(self, state, layout):
        jacobian = state.frame_jacobian(self.frame)
        return ContactRows(jacobian, jacobian, self._eq_force, -state.frame_drift(self.frame),
                           layout.accel_scale, self._in_force, self._in_lower, self._in_upper,
                           self._groups)

    def fallback_force(self, f_leg_des: np.ndarray) -> tuple[np.ndarray, set[str]]:
        """Force used when the QP fails: none [N]."""
        return np.zeros(3), set()


class FootContact(Contact):
    """A foot in stance, made of ``k`` contact points (multibody robots, ``rigid_foot``).

    Each point ``i`` (a frame on the foot, e.g. a sole corner) carries a world-frame force
    ``f_i`` that enters the dynamics as ``J_i^T f_i``; each is inside the friction pyramid
    ``|f_i,x|, |f_i,y| <= mu f_i,z`` (which makes it unilateral, ``f_i,z >= 0``: no separate
    rows, as in TSID), so the centre of pressure stays in the convex hull of the points (on the
    sole).  Their sum is at most ``max_force`` times the
    ramp factor (:meth:`set_ramp`: 0 -> 1 while a contact is added, so the force does not jump).

    The foot does not move: with a flat foot (``k >= 3``) the 6D acceleration of ``frame`` is
    ``-damping * twist`` (linear rows first, world-aligned); with one point only its linear
    acceleration is constrained (a point foot can roll).  The damping [1/s] drains the drift of
    a foot that the simulator lets slide a little.  Its inequality rows are constant (flat
    ground): only the force limit's bound changes.

    With ``offsets`` (k, 3), the points' positions in ``frame`` [m], a flat foot's point
    Jacobians come from the frame's 6D Jacobian (``J_i = J_lin - [R o_i]x J_ang``) instead of
    one Pinocchio frame each.
    """

    constant_inequalities = True

    def __init__(self, name: str, frame: str, points: tuple[str, ...], mu: float,
                 max_force: float, damping: float = 0.0, offsets: np.ndarray | None = None):
        if not points:
            raise ValueError(f"FootContact {name!r}: needs at least one contact point")
        self.name = name
        self.frame = frame
        self.points = tuple(points)
        self.mu = float(mu)
        self.max_force = float(max_force)
        self.damping = float(damping)
        k = len(self.points)
        self.n_points = k
        self.spatial = k >= 3
        self.offsets = None
        if offsets is not None and self.spatial:
            self.offsets = np.array(offsets, dtype=float).reshape(k, 3)
        self._jacobian = None
        # per point the friction pyramid |f_x|, |f_y| <= mu f_z, which also keeps f_z >= 0
        # (pushing only), and one row for the foot: sum f_z <= max_force
        pyramid = _pyramid_rows(self.mu)
        rows = np.zeros((4 * k + 1, 3 * k))
        for i in range(k):
            rows[1 + 4 * i:5 + 4 * i, 3 * i:3 * i + 3] = pyramid
            rows[0, 3 * i + 2] = 1.0
        self._in_force = rows
        self._in_lower = np.full(4 * k + 1, -np.inf)
        self._in_upper = np.concatenate([[self.max_force], np.zeros(4 * k)])
        self._groups = ((None, FORCE_LIMIT),) + ((None, FRICTION),) * (4 * k)
        self._eq_force = np.zeros((6 if self.spatial else 3, 3 * k))
        self._eq_rhs = np.zeros(6 if self.spatial else 3)

    def frames(self):
        return () if self.offsets is not None else self.points

    def frames_with_derivatives(self):
        return () if self.spatial else (self.frame,)

    def spatial_frames(self) -> tuple[str, ...]:
        """Frames whose 6D Jacobian, twist and drift the state must compute."""
        return (self.frame,) if self.spatial else ()

    def set_ramp(self, fraction: float) -> None:
        """Scale the largest total normal force by ``fraction`` in [0, 1]."""
        self._in_upper[0] = self.max_force * min(max(fraction, 0.0), 1.0)

    def compute(self, state, layout):
        if self._jacobian is None or self._jacobian.shape[1] != layout.nv:
            self._jacobian = np.zeros((3 * self.n_points, layout.nv))
            self._products = np.zeros((2, self.n_points, layout.nv))  # scratch of _point_rows
        if self.offsets is not None:
            self._point_jacobians(state, layout.nv)
        else:
            for i, point in enumerate(self.points):
                self._jacobian[3 * i:3 * i + 3] = state.frame_jacobian(point)
        if self.spatial:
            eq_vdot = state.frame_jacobian6(self.frame)
            np.multiply(state.frame_twist(self.frame), -self.damping, out=self._eq_rhs)
            self._eq_rhs -= state.frame_drift6(self.frame)
        else:
            eq_vdot = state.frame_jacobian(self.frame)
            np.multiply(state.frame_velocity(self.frame), -self.damping, out=self._eq_rhs)
            self._eq_rhs -= state.frame_drift(self.frame)
        return ContactRows(self._jacobian, eq_vdot, self._eq_force, self._eq_rhs,
                           layout.accel_scale, self._in_force, self._in_lower, self._in_upper,
                           self._groups)

    def _point_jacobians(self, state: WbcState, nv: int) -> None:
        """The points' (3, nv) Jacobians from the frame's 6D one: ``J_i = J_lin - r_i x J_ang``
        with the arms ``r_i`` (k, 3) in the world frame [m], row by row into ``_jacobian``."""
        jacobian6 = state.frame_jacobian6(self.frame)
        arms = self.offsets @ state.frame_rotation(self.frame).T  # (k, 3) world
        rx, ry, rz = arms[:, 0:1], arms[:, 1:2], arms[:, 2:3]
        wx, wy, wz = jacobian6[3], jacobian6[4], jacobian6[5]
        points = self._jacobian.reshape(self.n_points, 3, nv)
        self._cross_row(points[:, 0], jacobian6[0], ry, wz, rz, wy)
        self._cross_row(points[:, 1], jacobian6[1], rz, wx, rx, wz)
        self._cross_row(points[:, 2], jacobian6[2], rx, wy, ry, wx)

    def _cross_row(self, out, linear, r1, w1, r2, w2) -> None:
        """``out = linear - (r1 * w1 - r2 * w2)`` (k, nv), in the scratch buffers."""
        first, second = self._products
        np.multiply(r1, w1, out=first)
        np.multiply(r2, w2, out=second)
        np.subtract(first, second, out=first)
        np.subtract(linear, first, out=out)
