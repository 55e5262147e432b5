"""Assemble the whole-body QP into an inspectable :class:`QpProblem` (solving: :mod:`.solver`).

The problem, in the normalised variables ``x = x_phys / layout.scale``::

    minimise    1/2 x^T H x + g^T x
    subject to  A x = b            dynamics M v_dot + h = S^T tau + sum J_c^T f_c (all nv rows;
                                   the root rows are the unactuated ones), contact equalities
                l <= C x <= u      contact inequalities, torque limits

``H, g`` sum the tasks' ``1/2 w ||(A_t x_phys - b_t) / unit_t||^2``.  Dynamics rows are divided by
``layout.force_scale``.

With ``eliminated`` actuated coordinates (multibody robots, as TSID does) the torques are not
variables: ``x = [v_dot, f]``, only the unactuated (root) dynamics rows are equalities, the
torques ``tau = (M v_dot + h - J^T f)[actuated]`` are recovered from the actuated rows
(:meth:`QpBuilder.torques`) and their limits are inequalities on that expression: the same
problem in fewer variables.  :class:`QpBuilder` writes into preallocated buffers each tick (constant
parts, e.g. the regularisation and the actuation matrix, are built once).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from ..errors import BidError
from .contacts import Contact
from .layout import VariableLayout
from .state import WbcState
from .tasks import Task


class NoSolutionFound(BidError, RuntimeError):
    """ProxQP did not solve the QP of a tick.  ``problem`` is a copy of the :class:`QpProblem`,
    so the failure can be saved (e.g. ``np.savez``) and replayed."""

    def __init__(self, problem: "QpProblem", status: str, iterations: int):
        self.problem = problem
        self.status = status
        self.iterations = iterations
        super().__init__(f"whole-body QP not solved: ProxQP status {status} after {iterations} "
                         f"iterations (n = {problem.layout.n}, n_eq = {problem.A.shape[0]}, "
                         f"n_in = {problem.C.shape[0]}, contacts: "
                         f"{', '.join(problem.layout.contacts) or 'none'})")


@dataclass(frozen=True, eq=False)
class QpProblem:
    """One tick's QP in normalised variables (see the module docstring).

    The arrays may be the builder's buffers, overwritten at the next tick: :meth:`copy` keeps them.

    Attributes:
        H, g: cost ``1/2 x^T H x + g^T x``.
        A, b: equalities ``A x = b``; ``eq_labels`` names each row.
        C, l, u: inequalities ``l <= C x <= u``; ``in_groups`` gives per row the
            (lower-bound group, upper-bound group), e.g. ("unilateral", "force_limit").
        layout: variable layout; ``layout.to_physical(x)`` gives SI units.
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    layout: VariableLayout
    eq_labels: tuple[str, ...]
    in_groups: tuple

    def copy(self) -> "QpProblem":
        """A copy whose arrays are independent of the builder."""
        return replace(self, **{name: getattr(self, name).copy()
                                for name in ("H", "g", "A", "b", "C", "l", "u")})

    def objective(self, x: np.ndarray) -> float:
        """Cost ``1/2 x^T H x + g^T x`` at normalised ``x``."""
        return float(0.5 * x @ self.H @ x + self.g @ x)


class QpBuilder:
    """Builds :class:`QpProblem` for a fixed layout into preallocated buffers."""

    def __init__(self, layout: VariableLayout, contacts: Sequence[Contact], state: WbcState,
                 torque_limits: np.ndarray, eliminated: int = 0):
        self.layout = layout
        n, nv = layout.n, layout.nv
        if eliminated and layout.n_tau:
            raise BidError("QpBuilder: torques are either variables or eliminated, not both")
        self.eliminated = int(eliminated)
        rows = [contact.compute(state, layout) for contact in contacts]
        n_dyn = nv - self.eliminated  # dynamics rows that are equalities
        self.n_dyn = n_dyn
        n_eq = n_dyn + sum(len(r.eq_rhs) for r in rows)
        self.limited = np.flatnonzero(np.isfinite(torque_limits))
        n_in = sum(len(r.in_lower) for r in rows) + len(self.limited)
        self.H = np.zeros((n, n))
        self.g = np.zeros(n)
        self.A = np.zeros((n_eq, n))
        self.b = np.zeros(n_eq)
        self.C = np.zeros((n_in, n))
        self.l = np.zeros(n_in)
        self.u = np.zeros(n_in)
        root_nv = nv - layout.n_tau - self.eliminated
        self.root_nv = root_nv
        # dynamics in physical units, [M | -J^T] (nv, nv + n_forces); the torques act on the
        # actuated rows
        self.dynamics = np.zeros((nv, nv + layout.n_forces))
        # constant block: -S^T tau in the actuated dynamics rows (normalised)
        self.A[root_nv:n_dyn, layout.tau] = -np.eye(layout.n_tau) * layout.torque_scale \
            / layout.force_scale
        eq_labels = ["dynamics:root"] * root_nv + ["dynamics:joints"] * layout.n_tau
        in_groups: list = []
        for contact, r in zip(contacts, rows):
            eq_labels += [f"contact:{contact.name}"] * len(r.eq_rhs)
            in_groups += list(r.in_groups)
        start = n_in - len(self.limited)
        self._torque_rows = slice(start, n_in)
        self._limits = np.asarray(torque_limits, dtype=float)[self.limited]
        for k, joint in enumerate(self.limited):
            if not self.eliminated:
                self.C[start + k, layout.tau.start + joint] = 1.0
                self.u[start + k] = torque_limits[joint] / layout.torque_scale
                self.l[start + k] = -self.u[start + k]
            in_groups.append(("torque_limit", "torque_limit"))
        self.eq_labels = tuple(eq_labels)
        self.in_groups = tuple(in_groups)
        self._constant_key: tuple | None = None
        self._nf = nv + layout.n_forces
        self._dynamics_scale = layout.scale[:self._nf] * (1.0 / layout.force_scale)
        self._torque_row_scale = layout.scale[:self._nf] * (1.0 / layout.torque_scale)
        self._limited_rows = root_nv + self.limited
        self._built = False  # constant inequality rows of contacts are written once
        self._H_const = np.zeros((n, n))
        self._g_const = np.zeros(n)
        self._stacked_A = np.zeros((0, nv))  # rows of the vdot_only tasks (see _build_cost)
        self._stacked_b = np.zeros(0)
        # the limited joints' rows of the dynamics: a slice when they are contiguous (all
        # joints limited), which reads them without a copy
        limited_rows = root_nv + self.limited
        if len(limited_rows) and np.array_equal(
                limited_rows, np.arange(limited_rows[0], limited_rows[0] + len(limited_rows))):
            self._limited_rows = slice(int(limited_rows[0]), int(limited_rows[-1]) + 1)
        self._neg_limits = -self._limits
        self._limit_margin = np.zeros(len(self._limits))
        self.problem = QpProblem(self.H, self.g, self.A, self.b, self.C, self.l, self.u, layout,
                                 self.eq_labels, self.in_groups)

    def build(self, state: WbcState, tasks: Sequence[Task],
              contacts: Sequence[Contact]) -> QpProblem:
        """Fill the buffers for this tick from ``state`` (already updated) and return the problem."""
        self._build_cost(state, tasks)
        self._build_constraints(state, contacts)
        self._nonlinear = state.nonlinear
        self._built = True
        return self.problem

    def _build_cost(self, state: WbcState, tasks: Sequence[Task]) -> None:
        """``H``, ``g``: the constant tasks' cached sum plus the other tasks of this tick.

        The ``vdot_only`` tasks write their rows, scaled by ``sqrt(weight) / unit`` (and the
        acceleration scale), into one stacked buffer (:meth:`Task.fill_vdot`), whose Gram
        matrix is one product."""
        layout = self.layout
        nv = layout.nv
        key = tuple([(id(t), t.weight) for t in tasks if t.constant])
        if key != self._constant_key:
            self._H_const[:] = 0.0
            self._g_const[:] = 0.0
            for task in tasks:
                if task.constant:
                    self._add_task(task, state, self._H_const, self._g_const)
            self._constant_key = key
        self.H[:] = self._H_const
        self.g[:] = self._g_const
        rows = 0
        for task in tasks:
            if task.constant or task.weight <= 0.0:
                continue
            if task.vdot_only:
                k = task.n_rows(layout)
                A_rows, b_rows = self._stack_rows(rows, k)
                task.fill_vdot(state, layout, A_rows, b_rows)
                root = math.sqrt(task.weight) / task.unit(layout)
                np.multiply(A_rows, root * layout.accel_scale, out=A_rows)
                np.multiply(b_rows, root, out=b_rows)
                rows += k
            else:
                self._add_task(task, state, self.H, self.g)
        if rows:
            A_v, b_v = self._stacked_A[:rows], self._stacked_b[:rows]
            self.H[:nv, :nv] += A_v.T @ A_v
            self.g[:nv] -= A_v.T @ b_v

    def _stack_rows(self, start: int, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``start:start + k`` of the stacked task buffers (grown when needed)."""
        end = start + k
        if end > len(self._stacked_b):
            A = np.zeros((max(end, 2 * len(self._stacked_b)), self.layout.nv))
            b = np.zeros(len(A))
            A[:start] = self._stacked_A[:start]
            b[:start] = self._stacked_b[:start]
            self._stacked_A, self._stacked_b = A, b
        return self._stacked_A[start:end], self._stacked_b[start:end]

    def _build_constraints(self, state: WbcState, contacts: Sequence[Contact]) -> None:
        """Dynamics, contact and torque-limit rows of ``A, b`` and ``C, l, u``."""
        layout = self.layout
        nv, force_scale = layout.nv, layout.force_scale
        # ---- dynamics rows: (M v_dot - sum J^T f - S^T tau) / F = -h / F
        n_dyn = self.n_dyn
        dynamics = self.dynamics
        dynamics[:, :nv] = state.mass_matrix
        A, b, C, l, u = self.A, self.b, self.C, self.l, self.u
        eq_row, in_row = n_dyn, 0
        inv_force = 1.0 / force_scale
        for index, contact in enumerate(contacts):
            rows = contact.compute(state, layout)
            cols = layout.force(index)
            np.negative(rows.jacobian.T, out=dynamics[:, cols])
            k = len(rows.eq_rhs)
            eq = slice(eq_row, eq_row + k)
            np.multiply(rows.eq_vdot, layout.accel_scale / rows.eq_unit, out=A[eq, :nv])
            np.multiply(rows.eq_force, force_scale / rows.eq_unit, out=A[eq, cols])
            np.multiply(rows.eq_rhs, 1.0 / rows.eq_unit, out=b[eq])
            eq_row += k
            m = len(rows.in_lower)
            ineq = slice(in_row, in_row + m)
            if not (contact.constant_inequalities and self._built):
                C[ineq, cols] = rows.in_force
            np.multiply(rows.in_lower, inv_force, out=l[ineq])
            np.multiply(rows.in_upper, inv_force, out=u[ineq])
            in_row += m
        nf = self._nf
        np.multiply(dynamics[:n_dyn], self._dynamics_scale, out=A[:n_dyn, :nf])
        np.multiply(state.nonlinear[:n_dyn], -1.0 / force_scale, out=b[:n_dyn])
        if self.eliminated and len(self.limited):
            self._torque_limit_rows(state)

    def _torque_limit_rows(self, state: WbcState) -> None:
        """Eliminated torques: -tau_max <= (M v_dot - J^T f + h)[joint] <= tau_max, normalised
        by the torque scale [-]."""
        rows, nf = self._torque_rows, self._nf
        joints = self._limited_rows
        np.multiply(self.dynamics[joints], self._torque_row_scale, out=self.C[rows, :nf])
        h = state.nonlinear[joints]
        inv_torque = 1.0 / self.layout.torque_scale
        np.multiply(np.subtract(self._limits, h, out=self._limit_margin), inv_torque,
                    out=self.u[rows])
        np.multiply(np.subtract(self._neg_limits, h, out=self._limit_margin), inv_torque,
                    out=self.l[rows])

    def torques(self, x_phys: np.ndarray) -> np.ndarray:
        """Eliminated torques of a solution (physical units): (M v_dot + h - J^T f)[actuated]
        [N m]."""
        nf = self.layout.nv + self.layout.n_forces
        root = self.root_nv
        return self.dynamics[root:] @ x_phys[:nf] + self._nonlinear[root:]

    def _add_task(self, task: Task, state: WbcState, H: np.ndarray, g: np.ndarray) -> None:
        A, b = task.compute(state, self.layout)
        unit = task.unit(self.layout)
        A_n = A * (self.layout.scale / unit)
        weighted = task.weight * A_n.T
        H += weighted @ A_n
        g -= weighted @ (b * (1.0 / unit))


def build_qp(state: WbcState, tasks: Sequence[Task], contacts: Sequence[Contact],
             layout: VariableLayout, torque_limits: np.ndarray | None = None) -> QpProblem:
    """Assemble the QP of one tick (allocating; the controller reuses a :class:`QpBuilder`).

    ``state`` must be updated for the tick; ``layout.contacts`` must match ``contacts``.
    """
    if len(layout.contacts) != len(contacts):
        raise BidError(f"build_qp: layout has {len(layout.contacts)} contacts, got {len(contacts)}")
    limits = np.full(layout.n_tau, np.inf) if torque_limits is None else np.asarray(torque_limits)
    return QpBuilder(layout, contacts, state, limits).build(state, tasks, contacts).copy()
