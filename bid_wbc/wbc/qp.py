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
        self.problem = QpProblem(self.H, self.g, self.A, self.b, self.C, self.l, self.u, layout,
                                 self.eq_labels, self.in_groups)

    def build(self, state: WbcState, tasks: Sequence[Task],
              contacts: Sequence[Contact]) -> QpProblem:
        """Fill the buffers for this tick from ``state`` (already updated) and return the problem."""
        layout = self.layout
        nv, force_scale = layout.nv, layout.force_scale
        # ---- cost: constant tasks cached once, the others each tick
        key = tuple((id(t), t.weight) for t in tasks if t.constant)
        if key != self._constant_key:
            self._H_const[:] = 0.0
            self._g_const[:] = 0.0
            for task in tasks:
                if task.constant:
                    self._add_task(task, state, self._H_const, self._g_const)
            self._constant_key = key
        self.H[:] = self._H_const
        self.g[:] = self._g_const
        stacked_A, stacked_b = [], []
        for task in tasks:
            if task.constant or task.weight <= 0.0:
                continue
            if task.vdot_only:  # most tasks act on v_dot alone: stack them, one product below
                A, b = task.compute(state, layout)
                unit = task.unit(layout)
                root = math.sqrt(task.weight) / unit
                stacked_A.append(A[:, :nv] * (root * layout.accel_scale))
                stacked_b.append(b * root)
            else:
                self._add_task(task, state, self.H, self.g)
        if stacked_A:
            A_v = np.vstack(stacked_A)
            self.H[:nv, :nv] += A_v.T @ A_v
            self.g[:nv] -= A_v.T @ np.concatenate(stacked_b)
        # ---- dynamics rows: (M v_dot - sum J^T f - S^T tau) / F = -h / F
        n_dyn = self.n_dyn
        dynamics = self.dynamics
        dynamics[:, :nv] = state.mass_matrix
        eq_row, in_row = n_dyn, 0
        for index, contact in enumerate(contacts):
            rows = contact.compute(state, layout)
            cols = layout.force(index)
            dynamics[:, cols] = -rows.jacobian.T
            k = len(rows.eq_rhs)
            self.A[eq_row:eq_row + k, :nv] = rows.eq_vdot * (layout.accel_scale / rows.eq_unit)
            self.A[eq_row:eq_row + k, cols] = rows.eq_force * (force_scale / rows.eq_unit)
            self.b[eq_row:eq_row + k] = rows.eq_rhs * (1.0 / rows.eq_unit)
            eq_row += k
            m = len(rows.in_lower)
            if not (contact.constant_inequalities and self._built):
                self.C[in_row:in_row + m, cols] = rows.in_force
            self.l[in_row:in_row + m] = rows.in_lower * (1.0 / force_scale)
            self.u[in_row:in_row + m] = rows.in_upper * (1.0 / force_scale)
            in_row += m
        nf = self._nf
        np.multiply(dynamics[:n_dyn], self._dynamics_scale, out=self.A[:n_dyn, :nf])
        self.b[:n_dyn] = state.nonlinear[:n_dyn] * (-1.0 / force_scale)
        if self.eliminated and len(self.limited):
            # -tau_max <= (M v_dot - J^T f + h)[joint] <= tau_max, normalised by the torque scale
            joints = self._limited_rows
            torque_scale = layout.torque_scale
            self.C[self._torque_rows, :nf] = dynamics[joints] * self._torque_row_scale
            h = state.nonlinear[joints]
            self.u[self._torque_rows] = (self._limits - h) * (1.0 / torque_scale)
            self.l[self._torque_rows] = (-self._limits - h) * (1.0 / torque_scale)
        self._nonlinear = state.nonlinear
        self._built = True
        return self.problem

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
