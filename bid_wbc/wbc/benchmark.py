"""Timing of the whole-body QP on the point mass over a realistic sequence of stance ticks.

A stance of T_s = 0.15 s at 1 kHz: the CoM moves over a fixed foot at about 2.7 m/s, the desired
leg force is a vertical parabola peaking at 2000 N plus a horizontal cubic of about +-300 N (like
the paper's Fig. 7); stances alternate between the legs with a few flight ticks in between.
Used by ``benchmarks/bench_qp.py`` and ``bid-wbc bench``.
"""
from __future__ import annotations

import time

import numpy as np

from ..robot import load_robot
from .controller import QpStatus, WholeBodyController
from .settings import WbcSettings

STANCE_TICKS = 150  # T_s = 0.15 s at 1 kHz


def stance_sequence(n: int, mass: float = 50.0, gravity: float = 9.81):
    """Yield ``n`` stance ticks: (leg, com_pos, com_vel, foot_pos, f_com_des, first_tick)."""
    gravity_vector = np.array([0.0, 0.0, -gravity])
    for k in range(n):
        stance, tick = divmod(k, STANCE_TICKS)
        s = (tick + 0.5) / STANCE_TICKS                        # normalised stance time
        leg = "left" if stance % 2 == 0 else "right"
        side = 0.05 if leg == "left" else -0.05
        foot = np.array([0.4 * stance, side, 0.0])
        com = np.array([foot[0] - 0.2 + 0.4 * s, 0.5 * side * (1 - s), 0.97 - 0.05 * np.sin(np.pi * s)])
        vel = np.array([0.4 / 0.15, -0.5 * side / 0.15, -0.05 * np.pi / 0.15 * np.cos(np.pi * s)])
        f_z = 2000.0 * 4.0 * s * (1.0 - s)                     # parabola, peak 2000 N
        f_x = 300.0 * 6.0 * np.sqrt(3.0) * s * (1.0 - s) * (1.0 - 2.0 * s)  # cubic, peaks +-300 N
        f_y = -40.0 * np.sign(side) * 4.0 * s * (1.0 - s)
        f_leg = np.array([f_x, f_y, f_z])
        yield leg, com, vel, foot, f_leg + mass * gravity_vector, tick == 0


def qp_solve_times(samples: int = 2000, settings: WbcSettings | None = None) -> list[float]:
    """ProxQP update + solve time [us] of each of ``samples`` stance ticks."""
    return _run(samples, settings)["qp_times"]


def bench_qp(n: int = 2000, settings: WbcSettings | None = None) -> dict:
    """Median timings over ``n`` stance ticks, in microseconds.

    Returns ``dict(qp_us=..., step_us=..., iterations=..., solved_fraction=...)``: ``qp_us`` is
    ProxQP update + solve of one stance tick, ``step_us`` the whole ``wbc.step`` including
    Pinocchio and the QP assembly.
    """
    run = _run(n, settings)
    return dict(qp_us=float(np.median(run["qp_times"])), step_us=float(np.median(run["step_times"])),
                iterations=float(np.median(run["iterations"])),
                solved_fraction=run["solved"] / n, n_init=run["n_init"])


def _run(n: int, settings: WbcSettings | None) -> dict:
    robot = load_robot("point_mass_biped")
    wbc = WholeBodyController(robot, settings or WbcSettings())
    solve = wbc.solver.solve
    qp_times: list[float] = []

    def timed_solve(problem):
        start = time.perf_counter()
        out = solve(problem)
        qp_times.append((time.perf_counter() - start) * 1e6)
        return out

    wbc.solver.solve = timed_solve  # instance attribute shadows the method
    step_times, iterations, solved = [], [], 0
    for leg, com, vel, foot, f_com_des, first in stance_sequence(n, robot.mass):
        q, v = robot.state_from_com(com, vel)
        if first:  # a few flight ticks between stances (not timed)
            for _ in range(3):
                wbc.step(q, v, None, robot.mass * np.array([0.0, 0.0, -9.81]))
        start = time.perf_counter()
        result = wbc.step(q, v, foot, f_com_des, stance_leg=leg)
        step_times.append((time.perf_counter() - start) * 1e6)
        iterations.append(result.iterations)
        solved += result.status == QpStatus.SOLVED
    return dict(qp_times=qp_times, step_times=step_times, iterations=iterations, solved=solved,
                n_init=wbc.solver.n_init)
