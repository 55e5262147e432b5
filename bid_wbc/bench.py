"""Benchmarks behind ``bid-wbc bench``: planner replan, QP solve and closed-loop speed.

All figures are medians over repeated measurements on one core (the loop is single-threaded).
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from .config import load_controller
from .run import RunOptions, simulate
from .scenario import load_scenario
from .template import BidPlanner, Joystick


def _flight_planner() -> tuple[BidPlanner, np.ndarray, np.ndarray]:
    params = load_controller("paper").template
    joystick = Joystick()
    joystick.command((2.0, 0.0), 0.3)
    planner = BidPlanner(params, 1e-3, joystick)
    return planner, np.array([0.0, 0.0, 1.08]), np.array([2.0, 0.1, 0.5])  # ascending flight


def _median_us(call, samples: int, batch: int) -> float:
    times = []
    for _ in range(max(samples // batch, 5)):
        start = time.perf_counter()
        for _ in range(batch):
            call()
        times.append((time.perf_counter() - start) / batch * 1e6)
    return statistics.median(times)


def bench_replan(samples: int = 2000, batch: int = 20) -> float:
    """Median time [us] of one flight-tick replan (:meth:`BidPlanner.replan_flight`):
    touch-down prediction and both previewed stances (vertical, x and y with force focusing)."""
    planner, pos, vel = _flight_planner()
    return _median_us(lambda: planner.replan_flight(0.0, pos, vel), samples, batch)


def bench_planner_step(samples: int = 2000, batch: int = 20) -> float:
    """Median time [us] of a whole flight tick of the template (:meth:`BidPlanner.step`): the
    replan plus phase machine, swing-foot references and the output."""
    planner, pos, vel = _flight_planner()

    def tick():
        planner.machine.flight_ticks = 0
        planner.step(0.0, pos, vel)
    return _median_us(tick, samples, batch)


def bench_loop(tracker: str, repeats: int = 3, duration: float | None = None) -> float:
    """Median closed-loop speed [ticks/s] of the default 12 s scenario with ``tracker``."""
    scenario = load_scenario("default")
    if duration is not None:
        scenario = scenario.with_overrides(duration=duration)
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = simulate("paper", scenario, RunOptions(tracker=tracker))
        rates.append(result.summary["ticks"] / (time.perf_counter() - start))
    return statistics.median(rates)


def bench_qp(samples: int = 2000) -> float:
    """Median time [us] of one QP update + solve on a stance tick (see benchmarks/bench_qp.py)."""
    from .wbc.benchmark import qp_solve_times

    return statistics.median(qp_solve_times(samples))


def run_benchmarks(quick: bool = False) -> dict:
    """All benchmark figures as a dict (``bid-wbc bench --json``)."""
    repeats = 1 if quick else 3
    duration = 2.0 if quick else None
    results = {
        "replan_us": bench_replan(200 if quick else 4000),
        "planner_step_us": bench_planner_step(200 if quick else 4000),
        "loop_ticks_per_s": bench_loop("projection", repeats, duration),
    }
    try:
        results["qp_us"] = bench_qp(200 if quick else 4000)
        results["loop_qp_ticks_per_s"] = bench_loop("qp", repeats, duration)
    except ImportError as exc:  # the QP layer is optional at import time only in broken installs
        results["qp_error"] = str(exc)
    results["paper_matlab_ticks_per_s"] = 1000.0
    return results
