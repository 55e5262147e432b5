"""Timing of the whole-body QP on the point mass over a realistic sequence of stance ticks.

A stance of T_s = 0.15 s at 1 kHz: the CoM moves over a fixed foot at about 2.7 m/s, the desired
leg force is a vertical parabola peaking at 2000 N plus a horizontal cubic of about +-300 N (like
the paper's Fig. 7); stances alternate between the legs with a few flight ticks in between.

    python benchmarks/bench_qp.py            # prints the medians
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

try:
    import bid_wbc  # noqa: F401
except ModuleNotFoundError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bid_wbc.robot import load_robot
from bid_wbc.wbc import QpStatus, WbcSettings, WholeBodyController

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
        f_x = 300.0 * 6.0 * np.sqrt(3.0) * s * (1.0 - s) * (1.0 - 2.0 * s) / 1.0  # cubic, ~+-300 N
        f_y = -40.0 * np.sign(side) * 4.0 * s * (1.0 - s)
        f_leg = np.array([f_x, f_y, f_z])
        yield leg, com, vel, foot, f_leg + mass * gravity_vector, tick == 0


def bench_qp(n: int = 2000, settings: WbcSettings | None = None) -> dict:
    """Median timings over ``n`` stance ticks, in microseconds.

    Returns ``dict(qp_us=..., step_us=..., iterations=..., solved_fraction=...)``: ``qp_us`` is
    ProxQP update + solve of one stance tick, ``step_us`` the whole ``wbc.step`` including
    Pinocchio and the QP assembly.
    """
    robot = load_robot("point_mass_biped")
    wbc = WholeBodyController(robot, settings or WbcSettings())
    solve = wbc.solver.solve
    qp_times: list[float] = []

    def timed_solve(problem):
        start = time.perf_counter()
        out = solve(problem)
        qp_times.append(time.perf_counter() - start)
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
        step_times.append(time.perf_counter() - start)
        iterations.append(result.iterations)
        solved += result.status == QpStatus.SOLVED
    return dict(qp_us=float(np.median(qp_times) * 1e6), step_us=float(np.median(step_times) * 1e6),
                iterations=float(np.median(iterations)), solved_fraction=solved / n,
                n_init=wbc.solver.n_init)


if __name__ == "__main__":
    bench_qp(300)  # warm up
    for key, value in bench_qp().items():
        print(f"{key:16s} {value:10.3f}")
