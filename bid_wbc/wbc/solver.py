"""Persistent ProxQP solvers for :class:`bid_wbc.wbc.qp.QpProblem`.

One ``proxqp.dense.QP`` per problem size (stance and flight differ), built once with ``init``
(computing the Ruiz preconditioner), then each tick ``update`` (preconditioner kept: it costs
most of a cold solve, DESIGN pitfall 10) + ``solve`` warm-started from the previous result.
A warm start that fails is retried once from a cold start in the same tick; after a failure
the next tick starts cold.  The duality gap is part of the convergence test: without it a warm
start stays "solved" after a change of the bounds alone.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from proxsuite import proxqp

from .qp import QpProblem

_WARM = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
_COLD = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
_SOLVED = proxqp.PROXQP_SOLVED


class SolverOutput(NamedTuple):
    """Result of :meth:`QpSolver.solve`: normalised primal ``x`` and inequality multipliers
    ``z`` (> 0 at an active upper bound, < 0 at an active lower bound), both copies; the ProxQP
    status name and the iteration count."""

    x: np.ndarray
    z: np.ndarray
    solved: bool
    status: str
    iterations: int


class QpSolver:
    """Persistent ProxQP solvers, one per problem size (init once, then update + warm start)."""

    def __init__(self, eps_abs: float = 1e-9, max_iter: int = 200):
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self._solvers: dict[tuple[int, int, int], proxqp.dense.QP] = {}
        self._cold: set[tuple[int, int, int]] = set()
        self.n_init = 0  # number of ProxQP initialisations so far (for inspection / tests)

    def solve(self, problem: QpProblem) -> SolverOutput:
        """Solve ``problem``; never raises on a solver failure (see ``SolverOutput.solved``)."""
        H, A, C = problem.H, problem.A, problem.C
        key = (len(H), len(A), len(C))
        b, l, u = problem.b, problem.l, problem.u
        if not key[1]:
            A = b = None
        if not key[2]:
            C = l = u = None
        qp = self._solvers.get(key)
        warm = qp is not None and key not in self._cold
        if qp is None:
            qp = proxqp.dense.QP(*key)
            qp.settings.eps_abs = self.eps_abs
            qp.settings.eps_rel = 0.0
            qp.settings.max_iter = self.max_iter
            qp.settings.verbose = False
            # a warm start whose primal and dual residuals still vanish after an update of the
            # bounds alone (a contact's force ramp) is not optimal when its multipliers no longer
            # match the active set: without the duality-gap test ProxQP 0.8 reports it solved in
            # 0 iterations
            qp.settings.check_duality_gap = True
            qp.settings.eps_duality_gap_abs = self.eps_abs
            qp.settings.eps_duality_gap_rel = 0.0
            # set before init: switching to it after init, before a first solve, segfaults
            qp.settings.initial_guess = _WARM
            qp.init(H, problem.g, A, b, C, l, u, compute_preconditioner=True)
            self._solvers[key] = qp
            self.n_init += 1
            qp.solve()
        else:
            # keep the preconditioner of init (DESIGN pitfall 10)
            qp.update(H, problem.g, A, b, C, l, u, False)
            if warm:
                qp.solve()
            else:
                self._cold_solve(qp)
        results = qp.results
        info = results.info
        iterations = info.iter
        if warm and info.status != _SOLVED:
            # a warm start can mislead ProxQP at degenerate vertices (e.g. a zero leg force held
            # by friction and unilaterality at once: false PRIMAL_INFEASIBLE); retry cold once
            self._cold_solve(qp)
            results = qp.results
            info = results.info
            iterations += info.iter
        x = np.array(results.x)
        if info.status == _SOLVED and math.isfinite(x @ x):
            if self._cold:
                self._cold.discard(key)
            return SolverOutput(x, np.array(results.z), True, "PROXQP_SOLVED", iterations)
        self._cold.add(key)  # a failed result is no warm start for the next tick
        return SolverOutput(x, np.array(results.z), False, info.status.name, iterations)

    @staticmethod
    def _cold_solve(qp) -> None:
        qp.settings.initial_guess = _COLD
        qp.solve()
        qp.settings.initial_guess = _WARM

    def active_groups(self, problem: QpProblem, z: np.ndarray, tol: float = 1e-7) -> set[str]:
        """Names of the inequality groups with a non-zero multiplier (binding constraints)."""
        active: set[str] = set()
        if not z.any():
            return active
        groups = problem.in_groups
        for row in np.flatnonzero(np.abs(z) > tol):  # usually none or one
            lower, upper = groups[row]
            name = upper if z[row] > 0 else lower
            if name:
                active.add(name)
        return active
