"""From the template's desired leg force to the force the robot applies.

Three interchangeable trackers share one method, ``track``:

* :class:`DirectTracker` applies F_leg,des as it is (``--no-projection``; the paper's Fig. 12);
* :class:`ProjectionTracker` applies the point-foot projection (29), F = u u^T F_leg,des with u
  the unit vector from the CoM to the stance foot (``--no-qp``);
* :class:`WbcTracker` solves the whole-body QP of :mod:`bid_wbc.wbc` (the default pipeline).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .floats import new_named_tuple as _new

_ZERO3 = np.zeros(3)


# bits of ``qp_active``: which inequality groups of the QP bind at its solution
ACTIVE_UNILATERAL, ACTIVE_FRICTION, ACTIVE_FORCE_LIMIT, ACTIVE_TORQUE_LIMIT = 1, 2, 4, 8


def active_bits(names) -> int:
    """``qp_active`` bits of a collection of binding group names (see :mod:`bid_wbc.wbc`)."""
    bits = 0
    for name, bit in (("unilateral", ACTIVE_UNILATERAL), ("friction", ACTIVE_FRICTION),
                      ("force_limit", ACTIVE_FORCE_LIMIT), ("torque_limit", ACTIVE_TORQUE_LIMIT)):
        if name in names:
            bits |= bit
    return bits


class TrackResult(NamedTuple):
    """Leg force applied on the CoM (3,) [N], QP status code, iteration count and the bitmask of
    binding inequality groups (all 0 without the QP)."""

    f_leg: np.ndarray
    qp_status: int = 0
    qp_iterations: int = 0
    qp_active: int = 0


def project_on_leg(f_leg_des: np.ndarray, com_pos: np.ndarray, foot: np.ndarray) -> np.ndarray:
    """F_leg,f = u u^T F_leg,des (29), u = (foot - CoM) / |foot - CoM|."""
    u = foot - com_pos
    length2 = u.dot(u)  # ndarray.dot: the BLAS dot product of np.dot and @, without dispatch
    if length2 == 0.0:
        return _ZERO3.copy()
    scale = float(u.dot(f_leg_des)) / float(length2)
    ux, uy, uz = u.tolist()  # u * scale entry by entry: the same products
    return np.array((ux * scale, uy * scale, uz * scale))


_NO_FORCE = TrackResult(_ZERO3)
"""The projection's result in flight: no leg force."""


class DirectTracker:
    """Applies the template's desired leg force unchanged."""

    name = "direct"

    def track(self, com_pos, com_vel, stance_foot, f_leg_des) -> TrackResult:
        return TrackResult(f_leg_des)


class ProjectionTracker:
    """Applies the point-foot projection (29) of the desired leg force."""

    name = "projection"

    def track(self, com_pos, com_vel, stance_foot, f_leg_des) -> TrackResult:
        if stance_foot is None:
            return _NO_FORCE
        return _new(TrackResult, (project_on_leg(f_leg_des, com_pos, stance_foot), 0, 0, 0))


class WbcTracker:
    """Tracks the desired CoM force with the whole-body QP on a Pinocchio model.

    ``robot``: a :class:`bid_wbc.robot.RobotModel`; ``settings``: the ``[wbc]`` table parsed
    into :class:`bid_wbc.wbc.WbcSettings`.  The QP gets F_CoM,des = F_leg,des + m g.
    """

    name = "qp"

    def __init__(self, robot, settings, mass: float, gravity: float):
        from .wbc import WholeBodyController

        self.robot = robot
        self.controller = WholeBodyController(robot, settings, gravity=gravity)
        self.weight = np.array([0.0, 0.0, -mass * gravity])

    def track(self, com_pos, com_vel, stance_foot, f_leg_des) -> TrackResult:
        q, v = self.robot.state_from_com(com_pos, com_vel)
        result = self.controller.step(q, v, stance_foot, f_leg_des + self.weight)
        active = (ACTIVE_UNILATERAL * result.unilateral_active
                  | ACTIVE_FRICTION * result.friction_active
                  | ACTIVE_FORCE_LIMIT * result.force_limit_active
                  | ACTIVE_TORQUE_LIMIT * result.torque_limit_active)
        return TrackResult(result.f_contact, int(result.status), int(result.iterations), int(active))

