"""Weighted least-squares tasks of the whole-body QP.

A task is a residual ``A x_phys - b`` over the physical decision vector (see
:mod:`bid_wbc.wbc.layout`) with a weight; the QP minimises
``1/2 sum_t weight_t * || (A_t x_phys - b_t) / unit_t ||^2``, where ``unit_t`` is the reference
magnitude of the residual (a force [N], an acceleration [m/s^2] or a moment [N m]), so that weights
are dimensionless.  Tasks read :class:`bid_wbc.wbc.state.WbcState`; they never run Pinocchio.

Adding a task: subclass :class:`Task` and implement :meth:`Task.unit`; a task on v_dot alone
(``vdot_only = True``) implements :meth:`Task.n_rows` and :meth:`Task.fill_vdot`, which write
its rows into the QP builder's buffer (:meth:`Task.compute` is built on them), any other task
:meth:`Task.compute`.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .layout import VariableLayout
from .state import WbcState


class Task:
    """Base class: a weighted residual ``A x_phys - b``.

    Attributes:
        name: label (for inspection).
        weight: dimensionless weight (>= 0).
        constant: True when (A, b) never change, so the QP builder may cache its contribution.
        vdot_only: True when A is zero outside the v_dot columns (the builder then updates
            only the v_dot block of the cost).
    """

    name = "task"
    constant = False
    vdot_only = False

    def __init__(self, weight: float):
        self.weight = float(weight)

    def compute(self, state: WbcState, layout: VariableLayout) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(A, b)``: A is (k, layout.n) over the physical decision vector, b is (k,)."""
        if not self.vdot_only:
            raise NotImplementedError
        A = np.zeros((self.n_rows(layout), layout.n))
        b = np.empty(len(A))
        self.fill_vdot(state, layout, A[:, layout.vdot], b)
        return A, b

    def n_rows(self, layout: VariableLayout) -> int:
        """Number of rows k of a ``vdot_only`` task."""
        raise NotImplementedError

    def fill_vdot(self, state: WbcState, layout: VariableLayout, A_vdot: np.ndarray,
                  b: np.ndarray) -> None:
        """Write a ``vdot_only`` task's rows in place: ``A_vdot`` (k, nv), the v_dot columns of
        A (the others are zero), and ``b`` (k,); no allocation of A (the QP builder stacks the
        rows of all such tasks into one buffer).  :meth:`compute` is built on it."""
        raise NotImplementedError

    def unit(self, layout: VariableLayout) -> float:
        """Reference magnitude of the residual; residuals are divided by it."""
        return layout.accel_scale


class LinearMomentumTask(Task):
    """Rate of the centroidal linear momentum equals a desired CoM force.

    ``A_g,lin v_dot + dA_g,lin v = F_com,des`` [N]: for the point mass ``m a_com = F_com,des``,
    where the template gives ``F_com,des = F_leg,des + m g`` (28), g = (0, 0, -9.81) m/s^2.
    """

    vdot_only = True
    name = "linear_momentum"

    def __init__(self, weight: float):
        super().__init__(weight)
        self.target = np.zeros(3)  # F_com,des [N]

    def set_target(self, f_com_des: np.ndarray) -> None:
        """Desired rate of linear momentum = desired net force on the CoM [N]."""
        self.target[:] = f_com_des

    def n_rows(self, layout):
        return 3

    def fill_vdot(self, state, layout, A_vdot, b):
        A_vdot[:] = state.centroidal_map[:3]
        np.subtract(self.target, state.centroidal_drift[:3], out=b)

    def unit(self, layout):
        return layout.force_scale


class AngularMomentumTask(Task):
    """Rate of the centroidal angular momentum equals ``target`` (default 0) [N m]."""

    vdot_only = True
    name = "angular_momentum"

    def __init__(self, weight: float):
        super().__init__(weight)
        self.target = np.zeros(3)
        self.yaw_weight = 1.0  # relative weight of the rate about the world z axis

    def n_rows(self, layout):
        return 3

    def fill_vdot(self, state, layout, A_vdot, b):
        A_vdot[:] = state.centroidal_map[3:]
        np.subtract(self.target, state.centroidal_drift[3:], out=b)
        if self.yaw_weight != 1.0:  # the world z row weighted apart
            root = np.sqrt(self.yaw_weight)
            A_vdot[2] *= root
            b[2] *= root

    def unit(self, layout):
        return layout.torque_scale


class FramePositionTask(Task):
    """Frame acceleration follows a PD on its position (e.g. a swing foot) [m/s^2].

    ``J v_dot + Jdot v = a_ref + kp (p_ref - p) + kd (v_ref - v_frame)``.  The frame must be
    registered with the state (:meth:`WbcState.register_frame`).
    """

    vdot_only = True
    name = "frame_position"

    def __init__(self, frame: str, weight: float, kp: float, kd: float):
        super().__init__(weight)
        self.frame = frame
        self.name = f"frame_position:{frame}"
        self.kp = float(kp)
        self.kd = float(kd)
        self.position = np.zeros(3)
        self.velocity = np.zeros(3)
        self.acceleration = np.zeros(3)

    def set_reference(self, position: np.ndarray, velocity: np.ndarray | None = None,
                      acceleration: np.ndarray | None = None) -> None:
        """Reference position [m], velocity [m/s] and acceleration [m/s^2] of the frame."""
        self.position[:] = position
        self.velocity[:] = 0.0 if velocity is None else velocity
        self.acceleration[:] = 0.0 if acceleration is None else acceleration

    def n_rows(self, layout):
        return 3

    def fill_vdot(self, state, layout, A_vdot, b):
        frame = self.frame
        A_vdot[:] = state.frame_jacobian(frame)
        desired = (self.acceleration + self.kp * (self.position - state.frame_position(frame))
                   + self.kd * (self.velocity - state.frame_velocity(frame)))
        np.subtract(desired, state.frame_drift(frame), out=b)


class FrameOrientationTask(Task):
    """Frame angular acceleration follows a PD on its orientation [rad/s^2] (torso, swing foot).

    ``J_w v_dot + (Jdot v)_w = w_dot_ref + kp log3(R_ref R^T) + kd (w_ref - w)``, all in the
    world frame.  The frame must be registered with ``spatial=True``.
    """

    vdot_only = True
    name = "frame_orientation"

    def __init__(self, frame: str, weight: float, kp: float, kd: float):
        super().__init__(weight)
        self.frame = frame
        self.name = f"frame_orientation:{frame}"
        self.kp = float(kp)
        self.kd = float(kd)
        self.rotation = np.eye(3)
        self.angular_velocity = np.zeros(3)
        self.angular_acceleration = np.zeros(3)
        self.yaw_weight = 1.0  # relative weight of the rotation about the world z axis
        self.yaw_gains: tuple[float, float] | None = None  # (kp, kd) about z; None: kp, kd

    def set_reference(self, rotation: np.ndarray, angular_velocity: np.ndarray | None = None,
                      angular_acceleration: np.ndarray | None = None) -> None:
        """Reference rotation (3, 3), angular velocity [rad/s] and acceleration [rad/s^2]."""
        self.rotation[:] = rotation
        self.angular_velocity[:] = 0.0 if angular_velocity is None else angular_velocity
        self.angular_acceleration[:] = 0.0 if angular_acceleration is None else angular_acceleration

    def error(self, state: WbcState) -> np.ndarray:
        """Orientation error log3(R_ref R^T) (3,) [rad], world frame."""
        return pin.log3(self.rotation @ state.frame_rotation(self.frame).T)

    def n_rows(self, layout):
        return 3

    def fill_vdot(self, state, layout, A_vdot, b):
        A_vdot[:] = state.frame_jacobian6(self.frame)[3:]
        omega = state.frame_twist(self.frame)[3:]
        error, rate = self.error(state), self.angular_velocity - omega
        desired = self.angular_acceleration + self.kp * error + self.kd * rate
        if self.yaw_gains is not None:  # the world z axis with its own gains
            desired[2] = (self.angular_acceleration[2] + self.yaw_gains[0] * error[2]
                          + self.yaw_gains[1] * rate[2])
        np.subtract(desired, state.frame_drift6(self.frame)[3:], out=b)
        if self.yaw_weight != 1.0:  # the world z row weighted apart
            root = np.sqrt(self.yaw_weight)
            A_vdot[2] *= root
            b[2] *= root


class PostureTask(Task):
    """Actuated joint accelerations follow a PD towards a reference posture [rad/s^2].

    ``leg_rows`` (indices among the actuated joints) are the rows of the leg joints; their
    weight relative to the others is ``leg_weight`` (default 1).  With the feet on the ground
    the leg joints are fixed by the pelvis pose, so their posture rows act as a spring-damper
    on the pelvis (and the CoM): a lighter leg weight in stance lets the CoM follow the
    momentum task more closely, at the cost of the attitude those rows also hold.
    """

    vdot_only = True
    name = "posture"

    def __init__(self, q_ref: np.ndarray, root_nv: int, weight: float, kp: float, kd: float,
                 leg_rows: tuple[int, ...] = ()):
        super().__init__(weight)
        self.q_ref = np.array(q_ref, dtype=float)
        self.root_nv = int(root_nv)
        self.kp = float(kp)
        self.kd = float(kd)
        self.leg_rows = np.array(leg_rows, dtype=int)
        self.leg_weight = 1.0
        self._block: tuple | None = None  # (nv, leg_weight, A_vdot) of the last fill_vdot

    def n_rows(self, layout):
        return layout.nv - self.root_nv

    def _constant_block(self, nv: int) -> np.ndarray:
        """The v_dot columns of A, (nv - root_nv, nv): an identity on the joints, the leg rows
        times sqrt(leg_weight); rebuilt only when ``leg_weight`` (or nv) changes."""
        if self._block is None or self._block[:2] != (nv, self.leg_weight):
            root = self.root_nv
            block = np.zeros((nv - root, nv))
            block[:, root:nv] = np.eye(nv - root)
            if self._weighted_legs():
                block[self.leg_rows] *= np.sqrt(self.leg_weight)
            self._block = (nv, self.leg_weight, block)
        return self._block[2]

    def _weighted_legs(self) -> bool:
        return self.leg_weight != 1.0 and self.leg_rows.size > 0

    def fill_vdot(self, state, layout, A_vdot, b):
        root = self.root_nv
        A_vdot[:] = self._constant_block(layout.nv)
        error = pin.difference(state.model, state.q, self.q_ref)[root:]
        np.subtract(self.kp * error, self.kd * state.v[root:], out=b)
        if self._weighted_legs():  # the leg rows weighted apart
            b[self.leg_rows] *= np.sqrt(self.leg_weight)


class RegularisationTask(Task):
    """Small diagonal cost on v_dot, forces and torques (normalised), for a unique solution."""

    name = "regularisation"
    constant = True

    def __init__(self, acceleration: float, force: float, torque: float):
        super().__init__(1.0)
        self.weights = (float(acceleration), float(force), float(torque))

    def compute(self, state, layout):
        # rows pre-divided by each block's scale, so that unit() = 1 normalises nothing further
        diagonal = np.zeros(layout.n)
        diagonal[layout.vdot] = np.sqrt(self.weights[0]) / layout.accel_scale
        diagonal[layout.forces] = np.sqrt(self.weights[1]) / layout.force_scale
        diagonal[layout.tau] = np.sqrt(self.weights[2]) / layout.torque_scale
        return np.diag(diagonal), np.zeros(layout.n)

    def unit(self, layout):
        return 1.0
