"""Whole-body control of a multibody robot with feet (contact model ``rigid_foot``).

:class:`MultibodyController` is called by the loop in two steps per tick:

* :meth:`MultibodyController.observe` runs Pinocchio once on the measured ``q``, ``v`` and
  returns the CoM position and velocity the template plans from;
* :meth:`MultibodyController.solve` takes a :class:`FootCommand` (the template's desired CoM
  force, which feet are in stance, the swing-foot references, the heading) and returns the joint
  torques of a :class:`MultibodyResult`.

The QP is the one of :mod:`bid_wbc.wbc.qp` over ``[v_dot, corner forces]``, the torques
eliminated (recovered from the actuated rows of the dynamics, their limits as inequalities):

* every stance foot is a :class:`~bid_wbc.wbc.contacts.FootContact` (its contact points, each
  unilateral and in the friction pyramid; the foot does not accelerate);
* tasks: the centroidal linear momentum rate = F_CoM,des (28) in stance; the centroidal angular
  momentum rate = kp I_G e - kd (L - I_G w_ref) in stance, e the torso's orientation error and
  L the whole-body angular momentum (the feet's centre of pressure gives the moment, so the
  attitude is held without changing the CoM force, and little angular momentum is left at
  take-off to turn the torso in flight); the torso orientation (heading = the joystick's yaw, its yaw rate fed forward);
  swing feet: position PD on the template's spline (analytic velocity and acceleration) and,
  for flat feet, orientation (flat, yaw = heading); posture; regularisation.  Each weight may
  differ between stance and flight (:meth:`WbcSettings.weight`).
* torque limits from the URDF or robot.toml; a new contact's force limit ramps from 0 to
  ``max_leg_force`` over ``contact_ramp_time``.

On a solver failure the previous tick's torques are reused (``qp_status`` 2, fallback) or, in
strict mode, :class:`~bid_wbc.wbc.qp.NoSolutionFound` is raised.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import BidError
from ..floats import floats
from ..robot import LEGS, RobotModel
from . import compiled as _compiled
from . import solver as _solver
from .contacts import FootContact
from .controller import QpStatus
from .layout import VariableLayout
from .qp import NoSolutionFound, QpBuilder, QpProblem
from .settings import WEIGHTS, WbcSettings
from .solver import QpSolver
from .state import WbcState
from .tasks import (AngularMomentumTask, FrameOrientationTask, FramePositionTask,
                    LinearMomentumTask, PostureTask, RegularisationTask, Task)


class SwingReference(NamedTuple):
    """Reference of a swing foot's sole frame: position [m], velocity [m/s], acceleration
    [m/s^2], world frame."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclass
class FootCommand:
    """What the template asks of the whole body for one tick.

    Attributes:
        stance_legs: legs whose feet are contacts of the QP (0 left, 1 right; both for two-foot
            hopping; empty in flight).
        f_com_des: (3,) desired net force on the CoM, F_CoM,des = F_leg,des + m g [N] (28).
        contact_age: (2,) time since each foot's contact began [s] (drives the force ramp).
        swing: {leg: SwingReference} for the feet in swing.
        heading: desired torso yaw [rad]; ``yaw_rate`` [rad/s] fed forward.
        swing_heading: yaw the swing feet land with [rad] (None: ``heading``).
    """

    stance_legs: tuple[int, ...]
    f_com_des: np.ndarray
    contact_age: np.ndarray
    swing: dict
    heading: float = 0.0
    yaw_rate: float = 0.0
    swing_heading: float | None = None


@dataclass(frozen=True, eq=False)
class MultibodyResult:
    """Output of one tick: joint torques ``tau`` (n_actuated,) [N m] in Pinocchio's joint order,
    the ground force on each foot ``foot_force`` (2, 3) [N] planned by the QP (world frame),
    ``v_dot`` (nv,), the status and iteration count, and the binding inequality groups."""

    tau: np.ndarray
    foot_force: np.ndarray
    v_dot: np.ndarray
    status: QpStatus
    iterations: int
    active: frozenset

    @property
    def f_contact(self) -> np.ndarray:
        """Total ground force on the robot (3,) [N]."""
        # foot_force.sum(axis=0): of two rows, one addition per entry (the same numbers)
        (ax, ay, az), (bx, by, bz) = self.foot_force.tolist()
        return np.array((ax + bx, ay + by, az + bz))


def _root_body_frame(robot: RobotModel) -> str:
    for frame in robot.model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == 1:
            return frame.name
    raise BidError(f"robot {robot.name!r}: no body frame on the root joint")


def _leg_rows(model: pin.Model, robot: RobotModel) -> tuple[int, ...]:
    """Indices among the actuated joints of the leg joints: those between the root joint and a
    foot frame (each 1-DOF joint one row)."""
    rows: set[int] = set()
    for frame in robot.foot_frames:
        for joint in model.supports[model.frames[model.getFrameId(frame)].parentJoint]:
            if joint > 1 and model.joints[joint].nv == 1:  # not the universe, not the root
                rows.add(model.joints[joint].idx_v - robot.root_nv)
    return tuple(sorted(rows))


def _yaw_rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class MultibodyController:
    """Task-space inverse dynamics for a free-flyer robot with ``rigid_foot`` feet."""

    def __init__(self, robot: RobotModel, settings: WbcSettings | None = None,
                 gravity: float = 9.81, *, strict: bool | None = None):
        if robot.root_joint != "free_flyer" or robot.n_actuated == 0:
            raise BidError(f"robot {robot.name!r}: the multibody controller needs a free-flyer "
                           "robot with actuated joints")
        self.robot = robot
        s = self.settings = settings or WbcSettings()
        self.strict = s.strict if strict is None else bool(strict)
        mu = s.mu if s.mu is not None else robot.mu
        max_force = s.max_leg_force if s.max_leg_force is not None else robot.max_leg_force
        self.model = pin.Model(robot.model)
        self.model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
        self.state = state = WbcState(robot, self.model)
        self.foot_frames = robot.foot_frames
        self.feet: list[FootContact] = []
        for leg, frame, points, offsets in zip(LEGS, robot.foot_frames, robot.contact_frames,
                                               robot.contact_points):
            points = tuple(points)
            contact_frame = frame if len(points) >= 3 else points[0]
            self.feet.append(FootContact(leg, contact_frame, points, mu, max_force,
                                         s.contact_damping, offsets=offsets))
        self.flat_feet = all(foot.spatial for foot in self.feet)
        for foot in self.feet:
            for point in foot.frames():
                state.register_frame(point)
            for frame in foot.frames_with_derivatives():
                state.register_frame(frame, derivatives=True)
            for frame in foot.spatial_frames():
                state.register_frame(frame, spatial=True)
        self.torso_frame = _root_body_frame(robot)
        state.register_frame(self.torso_frame, spatial=True)
        scale = max(float(gravity), 1e-3)
        self._scales = (scale, robot.mass * scale, robot.mass * scale)
        self.momentum = LinearMomentumTask(s.w_momentum)
        self.angular = AngularMomentumTask(s.w_angular_momentum)
        self.torso = FrameOrientationTask(self.torso_frame, s.w_torso, s.torso_kp, s.torso_kd)
        self.torso.yaw_weight = s.torso_yaw_weight
        if (s.torso_yaw_kp, s.torso_yaw_kd) != (s.torso_kp, s.torso_kd):
            self.torso.yaw_gains = (s.torso_yaw_kp, s.torso_yaw_kd)
        self.angular.yaw_weight = s.angular_momentum_yaw_weight
        self.swing_position = [FramePositionTask(frame, s.w_swing_foot, s.swing_kp, s.swing_kd)
                               for frame in robot.foot_frames]
        for frame in robot.foot_frames:
            state.register_frame(frame, derivatives=True, spatial=self.flat_feet)
        self.swing_orientation = [FrameOrientationTask(frame, s.w_swing_foot, s.swing_kp,
                                                       s.swing_kd)
                                  for frame in robot.foot_frames] if self.flat_feet else []
        for task in self.swing_orientation:
            task.yaw_weight = s.swing_yaw_weight
        self.posture = PostureTask(robot.posture, robot.root_nv, s.w_posture, s.posture_kp,
                                   s.posture_kd, leg_rows=_leg_rows(self.model, robot))
        self.regularisation = RegularisationTask(s.reg_acceleration, s.reg_force, s.reg_torque)
        self.solver = QpSolver(s.eps_abs, s.max_iter, s.time_limit)
        self._builders: dict[tuple, QpBuilder] = {}
        self._weights: tuple = (None, {})  # (settings, {phase: {weight: value}}), see _phase_weights
        self._last_tau = np.zeros(robot.n_actuated)
        self.last_problem: QpProblem | None = None
        # the compiled tick ([wbc] compiled, bid_wbc.wbc.compiled): the same tick in C++; the
        # Python state, tasks and builders above stay for inspection and the strict mode
        self.compiled = None
        # a QpSolver replaced in this module (instrumentation, e.g. recording the problems)
        # is called by the Python path only: it keeps that path
        instrumented = QpSolver is not _solver.QpSolver
        if not instrumented and _compiled.use_compiled(s.compiled):
            self.compiled, frames, self._buffers = _compiled.build_tick(self)
            self.state = _compiled.CompiledState(self.compiled, state, frames,
                                                 self._buffers.state)
            n_act = robot.n_actuated
            self._outputs = (slice(0, n_act), slice(n_act, n_act + 6),
                             slice(n_act + 6, n_act + 6 + self.model.nv))
            self.solver = _compiled.CompiledSolverView(self.compiled)
            self._last_stance = 0  # bits of the legs in stance at the last solve

    @property
    def last_problem(self) -> QpProblem | None:
        """The QP of the last :meth:`solve` (the builder's buffers, overwritten at the next
        tick); for the compiled tick a copy of the extension's arrays."""
        if self.compiled is not None and self._last_problem is None and self.solver.n_init:
            self._last_problem = self._compiled_problem()
        return self._last_problem

    @last_problem.setter
    def last_problem(self, problem: QpProblem | None) -> None:
        self._last_problem = problem

    # ------------------------------------------------------------------ per tick
    def observe(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Run Pinocchio on the measured state; return the CoM position [m] and velocity [m/s]."""
        self.state.update(q, v)
        return self.state.com, self.state.com_velocity

    def foot_positions(self) -> np.ndarray:
        """(2, 3) world positions of the foot frames (sole centres) at the observed state [m]."""
        return np.array([self.state.frame_position(frame) for frame in self.foot_frames])

    def torso_rotation(self) -> np.ndarray:
        """(3, 3) world rotation of the torso at the observed state."""
        return self.state.frame_rotation(self.torso_frame)

    def solve(self, command: FootCommand) -> MultibodyResult:
        """The torques for this tick (call :meth:`observe` first)."""
        if self.compiled is not None:
            return self._solve_compiled(command)
        problem, contacts = self._prepare(command)
        out = self.solver.solve(problem)
        layout = problem.layout
        foot_force = np.zeros((2, 3))
        if out.solved:
            x = out.x * layout.scale
            for index, contact in enumerate(contacts):
                leg = LEGS.index(contact.name)
                foot_force[leg] = x[layout.force(index)].reshape(-1, 3).sum(axis=0)
            tau = self._builder.torques(x)
            self._last_tau[:] = tau
            active = frozenset(self.solver.active_groups(problem, out.z))
            return MultibodyResult(tau, foot_force, x[layout.vdot].copy(), QpStatus.SOLVED,
                                   out.iterations, active)
        if self.strict:
            raise NoSolutionFound(problem.copy(), out.status, out.iterations)
        return MultibodyResult(self._last_tau.copy(), foot_force, np.zeros(self.model.nv),
                               QpStatus.FALLBACK, out.iterations, frozenset())

    # ------------------------------------------------------------------ the compiled tick
    def _solve_compiled(self, command: FootCommand) -> MultibodyResult:
        """:meth:`solve` in the extension (:mod:`bid_wbc.wbc.compiled`)."""
        f_com_des = np.asarray(command.f_com_des, dtype=float)
        if f_com_des.shape != (3,) or not math.isfinite(f_com_des.dot(f_com_des)):
            raise BidError(f"f_com_des = {command.f_com_des!r}: must be 3 finite numbers")
        stance = 0
        for leg in command.stance_legs:
            stance |= 1 << leg
        inputs = self._buffers.input  # compiled.INPUTS: the layout Tick.solve reads
        swing_heading = command.swing_heading
        # f_com_des, contact_age, heading, yaw_rate, swing_heading in one conversion
        inputs[0:8] = (*f_com_des.tolist(), *floats(command.contact_age), command.heading,
                       command.yaw_rate, math.nan if swing_heading is None else swing_heading)
        swing = 0
        for leg, reference in command.swing.items():
            if not stance & (1 << leg):
                swing |= 1 << leg
                start = 8 + 9 * leg
                inputs[start:start + 3] = reference.position
                inputs[start + 3:start + 6] = reference.velocity
                inputs[start + 6:start + 9] = reference.acceleration
        solved, status, iterations, active = self.compiled.solve(stance, swing)
        out = self._buffers.output
        tau_rows, force_rows, vdot_rows = self._outputs
        tau, foot_force, v_dot = out[tau_rows].copy(), out[force_rows].reshape(2, 3), \
            out[vdot_rows].copy()
        foot_force = foot_force.copy()
        self._last_problem = None
        self._last_stance = stance
        if solved:
            return MultibodyResult(tau, foot_force, v_dot, QpStatus.SOLVED, iterations,
                                   _compiled.active_names(active))
        if self.strict:
            self._prepare(command)  # the Python path's problem of this tick, for the error
            raise NoSolutionFound(self._last_problem.copy(), status, iterations)
        return MultibodyResult(tau, foot_force, v_dot, QpStatus.FALLBACK, iterations, frozenset())

    def _compiled_problem(self) -> QpProblem:
        """The extension's last problem, with the Python builder's layout and labels."""
        builder = self._builder_for(tuple(self.feet[leg] for leg in (0, 1)
                                          if self._last_stance & (1 << leg)))
        H, g, A, b, C, l, u = self.compiled.problem()
        return QpProblem(H, g, A, b, C, l, u, builder.layout, builder.eq_labels,
                         builder.in_groups)

    def _state(self) -> WbcState:
        """The Python state of this tick (the compiled state's reference, updated)."""
        return self.state if self.compiled is None else self.state.reference()

    # ------------------------------------------------------------------ internals
    def _phase_weights(self, phase: str) -> dict[str, float]:
        """Every weight of :data:`~bid_wbc.wbc.settings.WEIGHTS` in ``phase`` ("stance" or
        "flight", :meth:`WbcSettings.weight`), looked up once per settings object."""
        settings, table = self._weights
        if settings is not self.settings:
            table = {name: {key: self.settings.weight(key, name) for key in WEIGHTS}
                     for name in ("stance", "flight")}
            self._weights = (self.settings, table)
        return table[phase]

    def _prepare(self, command: FootCommand):
        s, state = self.settings, self._state()
        phase = "stance" if command.stance_legs else "flight"
        weight = self._phase_weights(phase)
        f_com_des = np.asarray(command.f_com_des, dtype=float)
        if f_com_des.shape != (3,) or not math.isfinite(f_com_des @ f_com_des):
            raise BidError(f"f_com_des = {command.f_com_des!r}: must be 3 finite numbers")
        contacts = []
        for leg in sorted(command.stance_legs):
            foot = self.feet[leg]
            ramp = 1.0 if s.contact_ramp_time <= 0 else \
                (command.contact_age[leg] + 1e-12) / s.contact_ramp_time
            foot.set_ramp(ramp)
            contacts.append(foot)
        heading = _yaw_rotation(command.heading)
        swing_rotation = heading if command.swing_heading is None else \
            _yaw_rotation(command.swing_heading)
        yaw_rate = np.array([0.0, 0.0, command.yaw_rate])
        tasks: list[Task] = [self.regularisation]
        torso = self.torso
        torso.weight = weight["w_torso"]
        torso.yaw_weight = weight["torso_yaw_weight"]
        self.angular.yaw_weight = weight["angular_momentum_yaw_weight"]
        torso.set_reference(heading, yaw_rate)
        if torso.weight > 0:
            tasks.append(torso)
        if contacts:
            self.momentum.weight = weight["w_momentum"]
            self.momentum.set_target(f_com_des)
            tasks.append(self.momentum)
        angular = self.angular
        angular.weight = weight["w_angular_momentum"]
        if angular.weight > 0:
            if contacts and (s.angular_momentum_kp or s.angular_momentum_kd):
                rotation = state.frame_rotation(self.torso_frame)
                # locked centroidal inertia I_G: A_g maps the base's local angular velocity
                # to the angular momentum, so I_G = A_g[3:, 3:6] R^T
                inertia = state.centroidal_map[3:, 3:6] @ rotation.T
                momentum = state.centroidal_map[3:] @ state.v  # L [N m s]
                # PD on the whole-body angular momentum: what is left of it at take-off
                # turns the torso in flight
                angular.target[:] = (s.angular_momentum_kp * (inertia @ self._torso_error(state))
                                     - s.angular_momentum_kd * (momentum - inertia @ yaw_rate))
            else:
                angular.target[:] = 0.0
            tasks.append(angular)
        w_swing = weight["w_swing_foot"]
        for leg, reference in command.swing.items():
            if leg in command.stance_legs or w_swing <= 0:
                continue
            task = self.swing_position[leg]
            task.weight = w_swing
            task.set_reference(reference.position, reference.velocity, reference.acceleration)
            tasks.append(task)
            if self.swing_orientation:
                flat = self.swing_orientation[leg]
                flat.weight = w_swing
                flat.yaw_weight = weight["swing_yaw_weight"]
                flat.set_reference(swing_rotation, yaw_rate)
                tasks.append(flat)
        self.posture.weight = weight["w_posture"]
        self.posture.leg_weight = weight["posture_leg_weight"]
        if self.posture.weight > 0:
            tasks.append(self.posture)
        builder = self._builder = self._builder_for(contacts)
        self.last_problem = builder.build(state, tasks, contacts)
        return self.last_problem, contacts

    def _torso_error(self, state: WbcState) -> np.ndarray:
        """The torso's orientation error e (3,) [rad, world] that the angular-momentum task's
        ``angular_momentum_kp`` acts on, its roll and pitch each bounded by
        ``angular_momentum_error_max``.  With one foot down, the moment that turns the torso
        back comes mostly from the foot's lateral and fore-aft force (the sole's centre of
        pressure gives a few centimetres of lever): after a push, a 13 degree roll asked for
        more moment than the hip's torque gives and took the template's lateral force (biped3d:
        -190 N against +70 N planned, and the robot fell).  Bounded, the torso comes back over
        a few steps, and the CoM force stays the template's."""
        error = self.torso.error(state)
        bound = self.settings.angular_momentum_error_max
        if bound is not None:
            error[0] = min(max(error[0], -bound), bound)
            error[1] = min(max(error[1], -bound), bound)
        return error

    def _builder_for(self, contacts) -> QpBuilder:
        key = tuple(c.name for c in contacts)
        builder = self._builders.get(key)
        if builder is None:
            # torques eliminated (as TSID does): x = [v_dot, corner forces]
            layout = VariableLayout(self.model.nv, key, 0, *self._scales,
                                    contact_points=tuple(c.n_points for c in contacts))
            builder = QpBuilder(layout, contacts, self._state(), self.robot.torque_limits,
                                eliminated=self.robot.n_actuated)
            self._builders[key] = builder
        return builder

