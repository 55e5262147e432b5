"""Whole-body control: task-space inverse dynamics as a QP (ProxQP) on a Pinocchio model.

Decision vector ``x = [v_dot (nv), contact forces (3 per active contact), joint torques
(n_actuated)]``, built each tick from one :class:`WbcState` (Pinocchio runs once per tick):

* equalities: the dynamics ``M v_dot + h = S^T tau + J_c^T f`` (the root rows are the unactuated
  ones; for the point mass all 3 rows are), and per contact either ``J v_dot + Jdot v = 0``
  (rigid point foot) or "force along the leg" (massless leg, point foot);
* inequalities: pushing only, friction pyramid ``|f_x|, |f_y| <= mu f_z``, ``|f| <= max_leg_force``,
  torque limits;
* costs: centroidal linear momentum rate = F_com,des (the template's desired CoM force (28)),
  a tiny regularisation, and for multibody robots angular momentum, swing-foot and posture tasks.

For the point mass with all inequalities inactive, the leg force is the projection (29)
``u u^T F_leg,des`` (to about 1e-8 relative).

Usage::

    from bid_wbc.robot import load_robot
    from bid_wbc.wbc import WholeBodyController, WbcSettings, QpStatus
    robot = load_robot("point_mass_biped")
    wbc = WholeBodyController(robot, WbcSettings.from_table(config.wbc, source), gravity=9.81)
    q, v = robot.state_from_com(com_pos, com_vel)
    result = wbc.step(q, v, stance_foot, f_com_des)   # stance_foot=None in flight

Status codes (:class:`QpStatus`, logged as ``qp_status``):

* ``0 NO_CONTACT`` - flight and nothing actuated: the QP is skipped, ``v_dot`` is free fall
  ``M^-1 (-h)`` (the gravity vector for the point mass), ``f_contact = 0``;
* ``1 SOLVED`` - ProxQP converged to ``eps_abs``;
* ``2 FALLBACK`` - ProxQP failed (iteration limit, infeasible, non-finite result); the fallback was
  applied: each massless leg gives the projection (29) clipped to ``[0, max_leg_force]`` along the
  leg (zero if it would pull or the leg is outside the friction pyramid), rigid feet give no force,
  ``tau = 0``, ``v_dot = M^-1 (J^T f - h)``.  With ``strict=True`` :class:`NoSolutionFound` is
  raised instead; it carries the problem.
"""
from .contacts import Contact, ContactRows, LegContact, PointContact
from .controller import QpStatus, WbcResult, WholeBodyController
from .layout import VariableLayout
from .qp import NoSolutionFound, QpBuilder, QpProblem, build_qp
from .settings import WbcSettings
from .solver import QpSolver, SolverOutput
from .state import WbcState
from .tasks import (AngularMomentumTask, FramePositionTask, LinearMomentumTask, PostureTask,
                    RegularisationTask, Task)

__all__ = [
    "AngularMomentumTask", "Contact", "ContactRows", "FramePositionTask", "LegContact",
    "LinearMomentumTask", "NoSolutionFound", "PointContact", "PostureTask", "QpBuilder",
    "QpProblem", "QpSolver", "QpStatus", "RegularisationTask", "SolverOutput", "Task",
    "VariableLayout", "WbcResult", "WbcSettings", "WbcState", "WholeBodyController", "build_qp",
]
