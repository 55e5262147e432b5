"""Trackers: from the template's command to the plant's, as one :class:`TrackerOutput`.

* :class:`PointMassTracker`: the point mass; its leg force from one of the force laws of
  :mod:`bid_wbc.tracking` (direct, projection (29), or the whole-body QP on the point-mass
  model), its massless feet where the template puts them (on terrain, where they land).
* :class:`MultibodyTracker`: a floating-base robot with feet; the whole-body QP
  (:class:`~bid_wbc.wbc.multibody.MultibodyController`) gives the joint torques.  It keeps the
  touch-down bookkeeping: a stance foot becomes a contact of the QP from its own sensed
  touch-down on.
"""
from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from .estimation import RobotState
from .floats import clip as _clip, new_named_tuple as _new
from .sim.point_mass import PointMassCommand
from .templates import TemplateCommand
from .tracking import active_bits
from .wbc.multibody import FootCommand, MultibodyController, SwingReference


class TrackerOutput(NamedTuple):
    """The tracker's answer for one tick.

    Attributes:
        command: what the plant takes (:class:`~bid_wbc.sim.point_mass.PointMassCommand`, or
            the joint torques (n_actuated,) [N m]).
        f_contact: (3,) the contact force the tracker plans on the robot [N].
        qp_status: :class:`~bid_wbc.wbc.QpStatus` (0: no QP).
        qp_iterations: the QP's iterations this tick.
        qp_active: bits of the binding inequality groups (:mod:`bid_wbc.tracking`).
        foot_force: (2, 3) the QP's force on each foot [N], or None (the point mass).
        feet: (2, 3) where the feet are during the tick [m] when the tracker places them (the
            massless feet), else None (the estimator measured them).
        tau: the joint torques [N m] (empty for the point mass).
    """

    command: object
    f_contact: np.ndarray
    qp_status: int
    qp_iterations: int
    qp_active: int
    foot_force: np.ndarray | None
    feet: np.ndarray | None
    tau: np.ndarray


class Tracker(Protocol):
    def command(self, t: float, state: RobotState, command: TemplateCommand) -> TrackerOutput:
        """The plant's command for the tick at ``t`` [s]."""


_EMPTY = np.zeros(0)


class PointMassTracker:
    """The point mass's leg force from ``force_law`` (``track(com_pos, com_vel, stance_foot,
    f_leg_des)``, :mod:`bid_wbc.tracking`); ``place_feet(foot_refs, stance_leg) -> feet``
    says where the massless feet are (:meth:`~bid_wbc.sim.point_mass.PointMassBiped.feet_for`)."""

    def __init__(self, force_law, place_feet):
        self.force_law = force_law
        self.place_feet = place_feet

    def command(self, t: float, state: RobotState, command: TemplateCommand) -> TrackerOutput:
        leg = command.stance_leg
        feet = self.place_feet(command.foot_refs, leg)
        stance_foot = feet[leg] if leg >= 0 else None
        tracked = self.force_law.track(state.com_pos, state.com_vel, stance_foot,
                                       command.f_leg_des)
        f_leg = tracked.f_leg
        return _new(TrackerOutput, (_new(PointMassCommand, (f_leg, feet, leg)), f_leg,
                                    tracked.qp_status, tracked.qp_iterations,
                                    tracked.qp_active, None, feet, _EMPTY))


class MultibodyTracker:
    """Joint torques from the whole-body QP ``controller``, clipped to ``torque_limits`` [N m]
    (the QP meets them to its tolerance; the actuators never exceed them).  The controller's
    state must be the estimator's (one Pinocchio evaluation a tick)."""

    def __init__(self, controller: MultibodyController, torque_limits: np.ndarray):
        self.controller = controller
        self._high = np.asarray(torque_limits, dtype=float)
        self._low = -self._high
        self._touched = [False, False]  # per leg: a contact of the QP in this stance
        self._touch_time = [0.0, 0.0]  # per leg: t_s of its touch-down [s]
        self._bits: dict[frozenset, int] = {}  # active_bits of the groups' sets seen

    def command(self, t: float, state: RobotState, command: TemplateCommand) -> TrackerOutput:
        # a stance foot is a contact of the QP from its own touch-down on (with two feet, the
        # second may land a few ticks after the first); until then it keeps approaching its
        # target on the floor
        touched, touch_time = self._touched, self._touch_time
        t_stance, stance_legs = command.t_stance, command.stance_legs
        if t_stance == 0.0:
            touched[0] = touched[1] = False
        for leg in stance_legs:
            if not touched[leg] and (state.foot_contact[leg] or len(stance_legs) == 1):
                touched[leg] = True
                touch_time[leg] = t_stance
        contacts = tuple(leg for leg in stance_legs if touched[leg])
        refs, vels, accs = command.foot_refs, command.foot_vel, command.foot_acc
        swing = {leg: _new(SwingReference, (refs[leg], vels[leg], accs[leg]))
                 for leg in (0, 1) if leg not in contacts}
        age = np.array((t_stance - touch_time[0], t_stance - touch_time[1]))  # (2,) [s]
        result = self.controller.solve(FootCommand(
            contacts, command.f_com_des, age, swing, command.heading, command.yaw_rate,
            swing_heading=command.swing_heading))
        tau = _clip(result.tau, self._low, self._high)
        active = result.active
        bits = self._bits.get(active)
        if bits is None:
            bits = self._bits[active] = active_bits(active)
        return _new(TrackerOutput, (tau, result.f_contact, int(result.status), result.iterations,
                                    bits, result.foot_force, None, tau))
