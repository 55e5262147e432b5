"""Persistent ProxQP solvers for :class:`bid_wbc.wbc.qp.QpProblem`.

One ``proxqp.dense.QP`` per problem size (stance and flight differ), built once with ``init``
(computing the Ruiz preconditioner), then each tick ``update`` (the preconditioner of ``init``
is kept: recomputing it costs most of a cold solve) + ``solve`` warm-started from the previous
result.  A warm start that fails is retried once from a cold start in the same tick; after a
failure the next tick starts cold.  The duality gap is part of the convergence test: without it
a warm start stays "solved" after a change of the bounds alone.

Bounded work per tick: ``max_iter`` is the total of ProxQP's (inner) iterations over the warm
solve and its cold retry, the figure ``SolverOutput.iterations`` reports.  ProxQP bounds its
outer loop by ``settings.max_iter`` and each inner loop by ``settings.max_iter_in`` + 1
iterations (0.8: 1501 by default, so a failing solve ran 200 x 1501 iterations); the solver
sets both from the iterations left, their product never above it (:func:`iteration_limits`).
Reproducible: the same problems give the same results, bit for bit, in any process.  The
solver is ProxQP's portable build (:mod:`bid_wbc.wbc.proxsuite_build` says why), and every
problem is first copied into buffers that start on a 64-byte boundary (:func:`aligned_zeros`),
kept per problem size: vectorised sums over an array depend on where it starts in memory, and
NumPy places the caller's arrays (a view may start at any 8-byte offset) wherever its allocator
has room, which differs between processes.

No wall-clock time enters a solve by default: ``max_iter`` bounds the work.  ``time_limit`` [s]
(None by default) is an explicit option for a real robot's control loop: the cold retry is
skipped (the tick is a failure, ``SolverOutput.timed_out``) once the warm solve alone took
longer, so a solve then depends on the machine's speed and a simulated run is no longer a
function of its inputs.
"""
from __future__ import annotations

import math
import time
from typing import NamedTuple

import numpy as np
from .proxsuite_build import proxqp

from .qp import QpProblem

_WARM = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
_COLD = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
_SOLVED = proxqp.PROXQP_SOLVED
ALIGNMENT = 64
"""Byte boundary on which the arrays handed to ProxQP start (a cache line; AVX-512's width)."""


def aligned_zeros(shape, alignment: int = ALIGNMENT) -> np.ndarray:
    """A C-contiguous float64 array of zeros whose data starts on an ``alignment``-byte boundary."""
    shape = (shape,) if isinstance(shape, int) else tuple(shape)
    size = math.prod(shape)
    raw = np.zeros(size * 8 + alignment, dtype=np.uint8)
    start = -raw.ctypes.data % alignment
    return raw[start:start + size * 8].view(np.float64).reshape(shape)


class _Staging:
    """64-byte-aligned copies of one problem size's arrays, handed to ProxQP instead of the
    caller's (whose placement in memory differs from process to process)."""

    __slots__ = ("H", "g", "A", "b", "C", "l", "u")

    def __init__(self, n: int, n_eq: int, n_in: int):
        self.H, self.g = aligned_zeros((n, n)), aligned_zeros(n)
        self.A, self.b = aligned_zeros((n_eq, n)), aligned_zeros(n_eq)
        self.C, self.l, self.u = aligned_zeros((n_in, n)), aligned_zeros(n_in), aligned_zeros(n_in)

    def load(self, problem: QpProblem) -> tuple:
        """Copy ``problem`` in; return (H, g, A, b, C, l, u) for ProxQP (None for an empty
        block)."""
        np.copyto(self.H, problem.H)
        np.copyto(self.g, problem.g)
        A = b = C = l = u = None
        if len(self.b):
            np.copyto(self.A, problem.A)
            np.copyto(self.b, problem.b)
            A, b = self.A, self.b
        if len(self.l):
            np.copyto(self.C, problem.C)
            np.copyto(self.l, problem.l)
            np.copyto(self.u, problem.u)
            C, l, u = self.C, self.l, self.u
        return self.H, self.g, A, b, C, l, u


def iteration_limits(budget: int) -> tuple[int, int]:
    """ProxQP's ``(max_iter, max_iter_in)`` for at most ``budget`` >= 1 inner iterations in all.

    An outer iteration runs at most ``max_iter_in + 1`` inner ones, so the total is at most
    ``max_iter * (max_iter_in + 1)`` <= ``budget``: 20 outer x 10 inner for 200 (the solves of
    the shipped runs take up to 13 outer and 65 inner iterations in all, rarely more than 5 inner
    iterations per outer one).
    """
    budget = max(int(budget), 1)
    inner = max(math.isqrt(budget // 2), 1)
    return max(budget // inner, 1), inner - 1


class SolverOutput(NamedTuple):
    """Result of :meth:`QpSolver.solve`: normalised primal ``x`` and inequality multipliers
    ``z`` (> 0 at an active upper bound, < 0 at an active lower bound), both copies; the ProxQP
    status name, the iteration count (warm solve and cold retry together, <= ``max_iter``) and
    whether the time limit skipped the cold retry."""

    x: np.ndarray
    z: np.ndarray
    solved: bool
    status: str
    iterations: int
    timed_out: bool = False


class QpSolver:
    """Persistent ProxQP solvers, one per problem size (init once, then update + warm start)."""

    def __init__(self, eps_abs: float = 1e-9, max_iter: int = 200,
                 time_limit: float | None = None):
        """``time_limit`` [s]: None (default) for no wall-clock limit; a number > 0 skips the
        cold retry once the warm solve took longer (a real robot's loop; not reproducible)."""
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        if self.max_iter < 1:
            raise ValueError(f"max_iter = {max_iter!r}: must be >= 1")
        self.time_limit = None if time_limit is None else float(time_limit)
        if self.time_limit is not None and not self.time_limit > 0:
            raise ValueError(f"time_limit = {time_limit!r}: must be > 0 [s] or None")
        self._solvers: dict[tuple[int, int, int], proxqp.dense.QP] = {}
        self._staging: dict[tuple[int, int, int], _Staging] = {}
        self._cold: set[tuple[int, int, int]] = set()
        self._budgets: dict[int, int] = {}  # id(qp) -> the iteration budget its settings hold
        self.n_init = 0  # number of ProxQP initialisations so far (for inspection / tests)
        self.n_timeouts = 0  # ticks whose cold retry the time limit skipped

    def solve(self, problem: QpProblem) -> SolverOutput:
        """Solve ``problem``; never raises on a solver failure (see ``SolverOutput.solved``)."""
        key = (len(problem.H), len(problem.A), len(problem.C))
        staging = self._staging.get(key)
        if staging is None:
            staging = self._staging[key] = _Staging(*key)
        H, g, A, b, C, l, u = staging.load(problem)
        qp = self._solvers.get(key)
        warm = qp is not None and key not in self._cold
        started = time.perf_counter() if self.time_limit is not None else 0.0
        if qp is None:
            qp = proxqp.dense.QP(*key)
            qp.settings.eps_abs = self.eps_abs
            qp.settings.eps_rel = 0.0
            self._limit(qp, self.max_iter)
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
            qp.init(H, g, A, b, C, l, u, compute_preconditioner=True)
            self._solvers[key] = qp
            self.n_init += 1
            qp.solve()
        else:
            # keep the preconditioner of init (recomputing it costs most of a cold solve)
            qp.update(H, g, A, b, C, l, u, False)
            self._limit(qp, self.max_iter)
            if warm:
                qp.solve()
            else:
                self._cold_solve(qp)
        results = qp.results
        info = results.info
        iterations = info.iter
        timed_out = False
        if warm and info.status != _SOLVED and iterations < self.max_iter:
            # a warm start can mislead ProxQP at degenerate vertices (e.g. a zero leg force held
            # by friction and unilaterality at once: false PRIMAL_INFEASIBLE); retry cold once,
            # with the iterations and the time that are left
            if self.time_limit is not None and time.perf_counter() - started > self.time_limit:
                timed_out = True
                self.n_timeouts += 1
            else:
                self._limit(qp, self.max_iter - iterations)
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
        status = "TIME_LIMIT" if timed_out else info.status.name
        return SolverOutput(x, np.array(results.z), False, status, iterations, timed_out)

    def _limit(self, qp, budget: int) -> None:
        """Let the next ProxQP solve of ``qp`` run at most ``budget`` inner iterations (its
        settings are written only when the budget changes: the same each tick but after a cold
        retry)."""
        if self._budgets.get(id(qp)) != budget:
            qp.settings.max_iter, qp.settings.max_iter_in = iteration_limits(budget)
            self._budgets[id(qp)] = budget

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
