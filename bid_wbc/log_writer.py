"""Writes one row of the run log (:mod:`bid_wbc.log`) per tick, from the loop's values.

:meth:`LogWriter.before_step` fills what is known before the plant steps (the state, the
template's and the tracker's commands, the planned CoM path); :meth:`LogWriter.after_step` what
the step gives (the force that acted, the multibody robot's measured fields).
"""
from __future__ import annotations

import numpy as np

from .estimation import RobotState
from .log import FAULT_FIELDS, LogBuffer, multibody_fields
from .sim.perturbations import NO_FORCE
from .templates import TemplateCommand
from .trackers import TrackerOutput

_BEFORE_STEP = ("t", "com_pos", "com_vel", "phase", "stance_leg", "foot_pos", "f_leg_des",
                "f_ext", "foot_targets", "target_legs", "joystick_pos", "joystick_yaw", "cmd_vel",
                "cmd_yaw_rate", "t_stance", "qp_status", "qp_iterations", "qp_active",
                "f_contact", "com_td_target")
"""The fields :meth:`LogWriter.before_step` writes every tick, in the order it unpacks them."""

_MULTIBODY = ("q", "v", "tau", "foot_contact", "foot_force", "foot_force_qp")
"""The fields :meth:`LogWriter.after_step` writes for a multibody robot, in its order."""

PLAN_POINTS_PER_SEGMENT = 8
"""Points per segment of the logged planned CoM path (``com_plan``, five segments)."""


class LogWriter:
    """The log of a run of ``n_ticks`` ticks, with the nominal path of ``joystick``.

    ``robot``: a multibody robot (adds ``q``, ``v``, ``tau``, the feet's contacts and forces) or
    None; ``faulty``: adds the CoM state the controller saw (``com_pos_meas``,
    ``com_vel_meas``); ``template`` with ``record_plan``: adds the planned CoM path.
    """

    def __init__(self, n_ticks: int, joystick, robot=None, faulty: bool = False,
                 template=None, record_plan: bool = False):
        fields = multibody_fields(robot.nq, robot.nv, robot.n_actuated) if robot else {}
        if faulty:
            fields.update(FAULT_FIELDS)
        plan_points = 5 * PLAN_POINTS_PER_SEGMENT if record_plan else 0
        self.buffer = LogBuffer(n_ticks, plan_points, fields)
        self.arrays = self.buffer.arrays
        self.multibody = robot is not None
        self.faulty = faulty
        self.template = template if record_plan else None
        self.joystick = joystick
        self._columns = tuple(self.arrays[name] for name in _BEFORE_STEP)
        self._f_leg = self.arrays["f_leg"]
        self._multibody_columns = tuple(self.arrays[name] for name in _MULTIBODY) \
            if self.multibody else ()

    def before_step(self, k: int, t: float, state: RobotState, command: TemplateCommand,
                    output: TrackerOutput, typed: tuple[float, float, float],
                    f_ext: np.ndarray) -> None:
        """Row ``k`` (time ``t`` [s]) up to the step; ``typed``: the joystick's (vx, vy,
        yaw rate) as typed."""
        a = self.arrays
        joystick = self.joystick
        (times, com_pos, com_vel, phase, stance_leg, foot_pos, f_leg_des, f_ext_, foot_targets,
         target_legs, joystick_pos, joystick_yaw, cmd_vel, cmd_yaw_rate, t_stance, qp_status,
         qp_iterations, qp_active, f_contact, com_td_target) = self._columns
        times[k] = t
        com_pos[k] = state.true_com_pos
        com_vel[k] = state.true_com_vel
        if self.faulty:
            a["com_pos_meas"][k] = state.com_pos
            a["com_vel_meas"][k] = state.com_vel
        phase[k] = command.phase
        stance_leg[k] = command.stance_leg
        foot_pos[k] = output.feet if output.feet is not None else state.true_feet
        if command.stance_leg >= 0:  # in flight the row keeps the buffer's zeros
            f_leg_des[k] = command.f_leg_des
        if f_ext is not NO_FORCE:  # a tick without a push keeps the buffer's zeros
            f_ext_[k] = f_ext
        foot_targets[k] = command.foot_targets
        target_legs[k, 0], target_legs[k, 1] = command.target_legs  # faster than the tuple
        joystick_pos[k] = joystick.pos
        joystick_yaw[k] = joystick.yaw
        cmd_vel[k, 0], cmd_vel[k, 1] = typed[0], typed[1]
        cmd_yaw_rate[k] = typed[2]
        t_stance[k] = command.t_stance
        if output.qp_status or output.qp_iterations or output.qp_active:  # else 0, as the buffer
            qp_status[k] = output.qp_status
            qp_iterations[k] = output.qp_iterations
            qp_active[k] = output.qp_active
        f_contact[k] = output.f_contact
        com_td_target[k] = command.com_td_target
        if self.template is not None:
            a["com_plan"][k] = self.template.planned_path(command, t, state,
                                                          PLAN_POINTS_PER_SEGMENT)

    def after_step(self, k: int, state: RobotState, output: TrackerOutput, plant,
                   measured) -> dict[str, np.ndarray]:
        """The rest of row ``k``: the force that acted during the step, and for a multibody
        robot its state before the step, the torques the plant applied, the contacts and the
        measured and planned forces on the feet; ``measured``: the measurement after the step.
        :meth:`row` gives the row."""
        self._f_leg[k] = plant.applied_force(measured)
        if self.multibody:
            q, v, tau, foot_contact, foot_force, foot_force_qp = self._multibody_columns
            before = state.measurement
            q[k] = before.q
            v[k] = before.v
            tau[k] = plant.applied_command
            foot_contact[k] = before.foot_contact
            foot_force[k] = measured.foot_force
            foot_force_qp[k] = output.foot_force
        self.buffer.size = k + 1

    def row(self, k: int) -> dict[str, np.ndarray]:
        """Row ``k`` of every array (views, for live viewers)."""
        return self.buffer.row(k)

    def finish(self) -> dict[str, np.ndarray]:
        """The filled part of every array."""
        return self.buffer.finish()
