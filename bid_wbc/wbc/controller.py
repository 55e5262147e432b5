"""The whole-body controller called by the closed loop once per tick.

``WholeBodyController.step(q, v, stance_foot, f_com_des)`` updates the state (Pinocchio once),
sets the task targets, builds the QP into reused buffers, solves it with the persistent ProxQP
solver and returns a :class:`WbcResult`.  See :mod:`bid_wbc.wbc` for the status codes.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from enum import IntEnum

import numpy as np
import pinocchio as pin

from ..errors import BidError
from ..robot import RobotModel
from ..tomlio import finite_float
from .contacts import FORCE_LIMIT, FRICTION, UNILATERAL, Contact, LegContact, PointContact
from .layout import VariableLayout
from .qp import NoSolutionFound, QpBuilder, QpProblem
from .settings import WbcSettings
from .solver import QpSolver
from .state import WbcState
from .tasks import (AngularMomentumTask, FramePositionTask, LinearMomentumTask, PostureTask,
                    RegularisationTask, Task)

TORQUE_LIMIT = "torque_limit"


class QpStatus(IntEnum):
    """Outcome of one :meth:`WholeBodyController.step` (logged as ``qp_status``)."""

    NO_CONTACT = 0  # flight and nothing to control: QP skipped, v_dot = M^-1 (-h) (free fall)
    SOLVED = 1      # ProxQP solved the QP to eps_abs
    FALLBACK = 2    # ProxQP failed (max_iter, infeasible, non-finite); the fallback was applied


@dataclass(frozen=True, eq=False)
class WbcResult:
    """Output of one tick.

    Attributes:
        v_dot: (nv,) generalised acceleration [m/s^2] (point mass: CoM acceleration).
        f_contact: (3,) world-frame force the stance leg applies on the robot [N] (0 in flight).
        tau: (n_actuated,) joint torques [N m] (empty for the point mass).
        status: :class:`QpStatus`.
        iterations: ProxQP iterations (0 when the QP was skipped).
        unilateral_active: the leg would pull; the force was clipped at 0 (push only).
        friction_active: the friction pyramid binds (for a point foot the force cannot turn,
            so this means the leg leans out of the pyramid and the force is 0).
        force_limit_active: the leg force is at max_leg_force.
        torque_limit_active: a joint torque is at its limit.
            A group is active when one of its rows has a non-zero ProxQP multiplier; at a zero
            force held by several groups at once (pull *and* lean), more than one may be set.
        leg_direction: (3,) unit vector foot -> attachment of a massless stance leg (0 otherwise).
        solver_status: ProxQP's status name ("" when the QP was skipped).
    """

    v_dot: np.ndarray
    f_contact: np.ndarray
    tau: np.ndarray
    status: QpStatus
    iterations: int
    unilateral_active: bool
    friction_active: bool
    force_limit_active: bool
    torque_limit_active: bool
    leg_direction: np.ndarray
    solver_status: str = ""

    @property
    def active(self) -> tuple[str, ...]:
        """Names of the binding inequality groups."""
        flags = ((UNILATERAL, self.unilateral_active), (FRICTION, self.friction_active),
                 (FORCE_LIMIT, self.force_limit_active), (TORQUE_LIMIT, self.torque_limit_active))
        return tuple(name for name, on in flags if on)


def _vector3(value, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (3,) or not math.isfinite(array @ array):
        raise BidError(f"{name} = {value!r}: must be 3 finite numbers")
    return array


class WholeBodyController:
    """Task-space inverse dynamics on a :class:`RobotModel` (one instance per robot and loop).

    Args:
        robot: the loaded robot.
        settings: weights and solver settings (defaults when None).
        gravity: g [m/s^2], gravity acts along -z.
        strict: raise :class:`NoSolutionFound` on a solver failure instead of the fallback
            (default: ``settings.strict``).
    """

    def __init__(self, robot: RobotModel, settings: WbcSettings | None = None,
                 gravity: float = 9.81, *, strict: bool | None = None):
        self.robot = robot
        self.settings = settings or WbcSettings()
        self.gravity = finite_float(gravity, "gravity", minimum=0.0)
        self.strict = self.settings.strict if strict is None else bool(strict)
        self.mu = self.settings.mu if self.settings.mu is not None else robot.mu
        self.max_leg_force = (self.settings.max_leg_force if self.settings.max_leg_force is not None
                              else robot.max_leg_force)
        self.model = pin.Model(robot.model)  # own copy: its gravity is this controller's
        self.model.gravity.linear = np.array([0.0, 0.0, -self.gravity])
        self.state = WbcState(robot, self.model)
        self._zero_tau = np.zeros(self.model.nv)
        self.gravity_vector = np.array([0.0, 0.0, -self.gravity])
        accel_scale = self.gravity if self.gravity > 0 else 9.81
        self._scales = (accel_scale, robot.mass * accel_scale, robot.mass * accel_scale * 1.0)
        self._negligible_force2 = (1e-12 * self._scales[1]) ** 2  # [N^2]
        s = self.settings
        if robot.contact_model == "massless_leg_point_foot":
            self.contacts: dict[str, Contact] = {
                leg: LegContact(leg, robot.leg_attachment, self.mu, self.max_leg_force)
                for leg in ("left", "right")}
        else:
            self.contacts = {leg: PointContact(leg, robot.foot_frame(leg), self.mu,
                                               self.max_leg_force) for leg in ("left", "right")}
        self.momentum_task = LinearMomentumTask(s.w_momentum)
        self.regularisation = RegularisationTask(s.reg_acceleration, s.reg_force, s.reg_torque)
        self.extra_tasks: list[Task] = []
        if robot.root_joint == "free_flyer" and s.w_angular_momentum > 0:
            self.extra_tasks.append(AngularMomentumTask(s.w_angular_momentum))
        self.swing_tasks: dict[str, FramePositionTask] = {}
        if robot.n_actuated > 0:
            if robot.contact_model == "rigid_point_foot" and s.w_swing_foot > 0:
                self.swing_tasks = {leg: FramePositionTask(robot.foot_frame(leg), s.w_swing_foot,
                                                           s.swing_kp, s.swing_kd)
                                    for leg in ("left", "right")}
            if s.w_posture > 0:
                self.extra_tasks.append(PostureTask(robot.neutral(), robot.root_nv, s.w_posture,
                                                    s.posture_kp, s.posture_kd))
        for contact in self.contacts.values():
            for frame in contact.frames():
                self.state.register_frame(frame)
            for frame in contact.frames_with_derivatives():
                self.state.register_frame(frame, derivatives=True)
        for task in self.swing_tasks.values():
            self.state.register_frame(task.frame, derivatives=True)
        self.solver = QpSolver(s.eps_abs, s.max_iter, s.time_limit)
        self._builders: dict[tuple[str, ...], QpBuilder] = {}
        self.last_problem: QpProblem | None = None

    # ------------------------------------------------------------------ per tick
    def step(self, q: np.ndarray, v: np.ndarray, stance_foot: np.ndarray | None,
             f_com_des: np.ndarray, *, stance_leg: str | None = None,
             swing_targets: dict | None = None) -> WbcResult:
        """One control tick.

        Args:
            q, v: Pinocchio configuration and velocity (point mass: CoM position [m] and
                velocity [m/s], see :meth:`RobotModel.state_from_com`).
            stance_foot: world position of the stance foot [m], or None in flight.
            f_com_des: desired net force on the CoM, F_com,des = F_leg,des + m g [N] (28).
            stance_leg: "left" | "right"; required by rigid point feet, optional for massless legs.
            swing_targets: {leg: (position, velocity, acceleration)} of swing-foot frames
                (multibody robots only; ignored when the feet are not degrees of freedom).

        Raises:
            NoSolutionFound: in strict mode, when ProxQP fails (carries the problem).
            BidError: for malformed or non-finite inputs.
        """
        if stance_foot is None and self.robot.n_actuated == 0:
            # flight with nothing actuated: no QP, free fall (ABA, without the full state update)
            q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
            if not math.isfinite(q @ q + v @ v):
                raise BidError(f"state: q = {q}, v = {v} are not finite")
            self.last_problem = None
            v_dot = np.array(pin.aba(self.model, self.state.data, q, v, self._zero_tau))
            return WbcResult(v_dot, np.zeros(3), np.zeros(0), QpStatus.NO_CONTACT, 0, False, False,
                             False, False, np.zeros(3))
        problem, contacts = self._prepare(q, v, stance_foot, f_com_des, stance_leg, swing_targets)
        out = self.solver.solve(problem)
        leg = contacts[0] if contacts and isinstance(contacts[0], LegContact) else None
        leg_direction = leg.direction.copy() if leg is not None else np.zeros(3)
        layout = problem.layout
        if out.solved:
            x = out.x * layout.scale
            active = self.solver.active_groups(problem, out.z)
            v_dot = x[layout.vdot].copy()
            f_contact = x[layout.forces][:3].copy() if contacts else np.zeros(3)
            if leg is not None:
                # remove the solver-tolerance residue (a 1e-8 N pull, a component across the
                # leg) and keep v_dot consistent with the dynamics
                exact = leg.polish(f_contact)
                change = exact - f_contact
                if change @ change > self._negligible_force2:
                    correction = self.state.frame_jacobian(leg.attachment).T @ change
                    v_dot += np.linalg.solve(self.state.mass_matrix, correction)
                f_contact = exact
            return WbcResult(v_dot, f_contact, x[layout.tau].copy(),
                             QpStatus.SOLVED, out.iterations, UNILATERAL in active,
                             FRICTION in active, FORCE_LIMIT in active, TORQUE_LIMIT in active,
                             leg_direction, out.status)
        if self.strict:
            raise NoSolutionFound(problem.copy(), out.status, out.iterations)
        return self._fallback(contacts, out.status, out.iterations, leg_direction)

    def build_qp(self, q: np.ndarray, v: np.ndarray, stance_foot: np.ndarray | None,
                 f_com_des: np.ndarray, *, stance_leg: str | None = None,
                 swing_targets: dict | None = None) -> QpProblem | None:
        """The QP that :meth:`step` would solve for these inputs (a copy), or None in a flight
        tick that needs no QP.  Does not touch the solver."""
        problem, _ = self._prepare(q, v, stance_foot, f_com_des, stance_leg, swing_targets)
        return None if problem is None else problem.copy()

    # ------------------------------------------------------------------ internals
    def _prepare(self, q, v, stance_foot, f_com_des, stance_leg, swing_targets):
        f_com_des = _vector3(f_com_des, "f_com_des")
        self.state.update(q, v)
        contacts: list[Contact] = []
        if stance_foot is not None:
            foot = _vector3(stance_foot, "stance_foot")
            if stance_leg is None:
                if isinstance(self.contacts["left"], PointContact):
                    raise BidError("stance_leg is required with rigid point feet")
                stance_leg = "left"
            if stance_leg not in self.contacts:
                raise BidError(f"stance_leg = {stance_leg!r}: one of left, right")
            contact = self.contacts[stance_leg]
            if isinstance(contact, LegContact):
                contact.set_foot(foot)
            contacts.append(contact)
        elif self.robot.n_actuated == 0:
            self.last_problem = None
            return None, contacts
        tasks: list[Task] = [self.regularisation]
        if contacts:
            self.momentum_task.set_target(f_com_des)
            tasks.append(self.momentum_task)
        tasks += self.extra_tasks
        for leg, task in self.swing_tasks.items():
            if leg != stance_leg and swing_targets and leg in swing_targets:
                task.set_reference(*swing_targets[leg])
                tasks.append(task)
        key = tuple(contact.name for contact in contacts)
        builder = self._builders.get(key)
        if builder is None:
            layout = VariableLayout(self.model.nv, key, self.robot.n_actuated, *self._scales)
            builder = QpBuilder(layout, contacts, self.state, self.robot.torque_limits)
            self._builders[key] = builder
        self._f_com_des = f_com_des
        self.last_problem = builder.build(self.state, tasks, contacts)
        return self.last_problem, contacts

    def _fallback(self, contacts, solver_status, iterations, leg_direction):
        """Fallback when ProxQP fails: each massless leg applies the projection (29) of
        F_leg,des = F_com,des - m g clipped to [0, max_leg_force] along the leg (0 when the leg
        lies outside the friction pyramid), rigid feet apply no force, tau = 0, and v_dot is
        the forward dynamics M^-1 (J^T f - h)."""
        f_contact, active = np.zeros(3), set()
        generalized = -self.state.nonlinear.copy()
        if contacts:
            f_leg_des = self._f_com_des - self.robot.mass * self.gravity_vector
            f_contact, active = contacts[0].fallback_force(f_leg_des)
            jacobian = contacts[0].compute(self.state, self.last_problem.layout).jacobian
            generalized += jacobian.T @ f_contact
        v_dot = np.linalg.solve(self.state.mass_matrix, generalized)
        return WbcResult(v_dot, f_contact, np.zeros(self.robot.n_actuated), QpStatus.FALLBACK,
                         iterations, UNILATERAL in active, FRICTION in active,
                         FORCE_LIMIT in active, False, leg_direction, solver_status)
