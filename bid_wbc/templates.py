"""Templates: what the robot's CoM and feet should do this tick, as one :class:`TemplateCommand`.

A template plans from the :class:`~bid_wbc.estimation.RobotState` and its joystick (which the
loop commands and integrates each tick).  Two are built in:

* :class:`BidTemplate`: the paper's BID planner (:class:`bid_wbc.template.BidPlanner`);
* :class:`RaibertTemplate`: the Raibert baseline (:class:`bid_wbc.baseline.RaibertPlanner` on
  the point mass, :class:`bid_wbc.baseline.multibody.RaibertMultibodyPlanner` on a multibody
  robot).

Trackers read the command's plain fields only; what is the template's own (BID's stance plans,
Raibert's predicted steps) travels in ``extras`` for the log and the viewers.  A new template is
a class with ``joystick``, ``initial_feet``, :meth:`step` and :meth:`planned_path`
(``docs/extending.md``).
"""
from __future__ import annotations

from typing import Mapping, NamedTuple, Protocol

import numpy as np

from .estimation import RobotState
from .floats import new_named_tuple as _new


class TemplateCommand(NamedTuple):
    """What the template asks for the tick [t, t + dt].

    Attributes:
        phase: 0 flight, 1 stance.
        stance_leg: the template's stance leg (-1 in flight; 0 left, 1 right).
        stance_legs: the feet in stance (both with ``gait = "two_feet"``; empty in flight).
        t_stance: time in stance t_s [s] (0 in flight).
        f_com_des: (3,) desired net force on the CoM, F_CoM,des = F_leg,des + m g (28) [N].
        f_leg_des: (3,) desired leg force [N].
        foot_targets: (2, 3) the two upcoming foot targets, next first [m].
        target_legs: (2,) their legs.
        foot_refs, foot_vel, foot_acc: (2, 3) reference position [m], velocity [m/s] and
            acceleration [m/s^2] of the left and right foot (stance feet held).
        com_td_target: (3,) the CoM position planned for the next touch-down [m].
        heading: desired torso yaw [rad]; ``yaw_rate`` [rad/s] its rate.
        swing_heading: yaw the swing feet land with [rad].
        extras: the template's own plans, for the log and the viewers (BID: ``plan``, its
            :class:`~bid_wbc.template.TemplateOutput` with the stance plans).
    """

    phase: int
    stance_leg: int
    stance_legs: tuple[int, ...]
    t_stance: float
    f_com_des: np.ndarray
    f_leg_des: np.ndarray
    foot_targets: np.ndarray
    target_legs: tuple[int, int]
    foot_refs: np.ndarray
    foot_vel: np.ndarray
    foot_acc: np.ndarray
    com_td_target: np.ndarray
    heading: float
    yaw_rate: float
    swing_heading: float
    extras: Mapping


class Template(Protocol):
    """A running template.  ``joystick``: its :class:`~bid_wbc.template.Joystick`;
    ``initial_feet``: (2, 3) where it puts the feet before the first tick [m]."""

    joystick: object
    initial_feet: np.ndarray

    def step(self, t: float, state: RobotState) -> TemplateCommand:
        """Plan the tick starting at ``t`` [s]; raises :class:`~bid_wbc.errors.NoPlanError`
        when no plan exists from this state."""

    def planned_path(self, command: TemplateCommand, t: float, state: RobotState,
                     points_per_segment: int) -> np.ndarray:
        """The planned CoM path of this tick, (5 * points_per_segment, 3) [m], for drawing."""




def _command(out, joystick, ahead: float) -> TemplateCommand:
    """A planner's output as a :class:`TemplateCommand`; the swing feet land turned to the
    heading ``ahead`` seconds from now (the middle of their stance: in a turn the torso, held by
    the planted foot, then lags the joystick by no more than it leads)."""
    yaw, yaw_rate = joystick.yaw, joystick.yaw_rate
    return _new(TemplateCommand, (  # TemplateCommand(...), the fields in their order
        out.phase, out.stance_leg, out.stance_legs, out.t_stance, out.f_com_des, out.f_leg_des,
        out.foot_targets, out.target_legs, out.foot_refs, out.foot_vel, out.foot_acc,
        out.com_td_target, yaw, yaw_rate, yaw + yaw_rate * ahead, {"plan": out}))


class BidTemplate:
    """The BID planner (paper Sec. III) as a :class:`Template`."""

    def __init__(self, planner):
        self.planner = planner
        self.joystick = planner.joystick

    @property
    def initial_feet(self) -> np.ndarray:
        return self.planner.lift_pos

    def step(self, t: float, state: RobotState) -> TemplateCommand:
        out = self.planner.step(t, state.com_pos, state.com_vel, state.foot_contact, state.feet)
        first = out.preview[0]
        ahead = first.t_start - t
        ahead = 0.0 if ahead < 0.0 else ahead  # max(first.t_start - t, 0.0), without the call
        return _command(out, self.joystick, ahead + 0.5 * first.stance_time)

    def planned_path(self, command: TemplateCommand, t: float, state: RobotState,
                     points_per_segment: int) -> np.ndarray:
        return self.planner.planned_path(command.extras["plan"], t, state.com_pos,
                                         state.com_vel, points_per_segment)


class RaibertTemplate(BidTemplate):
    """The Raibert baseline (:mod:`bid_wbc.baseline`, point mass or multibody) as a
    :class:`Template`: its ``preview`` holds the two predicted steps
    (:class:`~bid_wbc.baseline.prediction.PredictedStep`)."""

    def step(self, t: float, state: RobotState) -> TemplateCommand:
        out = self.planner.step(t, state.com_pos, state.com_vel, state.foot_contact, state.feet)
        first = out.preview[0]
        return _command(out, self.joystick, max(first.t_touchdown - t, 0.0)
                        + 0.5 * (first.t_liftoff - first.t_touchdown))
