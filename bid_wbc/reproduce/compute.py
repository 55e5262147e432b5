"""Compute (Sec. V): closed-loop ticks per second with the projection (29) and with the whole-body
QP, against the paper's Matlab/Simulink loop (a bit over 1,000 ticks/s at 1 ms); and one QP
cross-check of a paper figure (Fig. 9, force in y)."""
from __future__ import annotations

import numpy as np

from ..bench import bench_loop
from ..config import load_controller
from ..run import RunOptions, simulate
from .common import Section, Settings, metric
from .fig9 import convergence, scenario_for, section_states

PAPER_TICKS = 1000.0


def run_bench(settings: Settings, section: Section) -> None:
    """Median loop speed of the default 12 s scenario (``bench_loop``), both pipelines."""
    what = (f"median of {settings.bench_repeats} closed-loop runs of the default scenario"
            f" ({settings.bench_duration or 12:g} s, 1 ms ticks, one core), wall time incl. logging")
    rate = bench_loop("projection", settings.bench_repeats, settings.bench_duration)
    section.metrics["loop_ticks_per_s"] = metric(
        rate, PAPER_TICKS, "ticks/s", "Sec. V", what + "; template + projection (29) + simulator",
        f"{rate / PAPER_TICKS:.0f} x the paper's Matlab/Simulink loop (other machine, other language).",
        higher_is_fine=True)
    try:
        qp_rate = bench_loop("qp", settings.bench_repeats, settings.bench_duration)
    except Exception as exc:  # the QP layer is developed in parallel; report, do not hide
        section.metrics["loop_qp_ticks_per_s"] = metric(
            None, PAPER_TICKS, "ticks/s", "Sec. V", what + "; template + whole-body QP",
            f"QP pipeline failed: {type(exc).__name__}: {exc}")
        return
    section.metrics["loop_qp_ticks_per_s"] = metric(
        qp_rate, PAPER_TICKS, "ticks/s", "Sec. V",
        what + "; template + whole-body QP (ProxQP on Pinocchio) + simulator",
        f"{qp_rate / PAPER_TICKS:.1f} x real time at 1 kHz; the paper's loop had no QP "
        "(it used the projection).", higher_is_fine=True)


def run_qp_crosscheck(settings: Settings, section: Section, fig9_section: Section) -> None:
    """Fig. 9 (force in y) once more through the QP: how close it stays to the projection run."""
    params = load_controller("paper").template
    try:
        result = simulate("paper", scenario_for("y", settings), RunOptions(tracker="qp"))
    except Exception as exc:
        section.details["qp_crosscheck"] = {"error": f"{type(exc).__name__}: {exc}"}
        return
    reference = fig9_section.artifacts["logs"]["y"]
    log = result.log
    n = min(len(log["t"]), len(reference["t"]))
    gap = float(np.linalg.norm(log["com_pos"][:n] - reference["com_pos"][:n], axis=1).max())
    times, _, states = section_states(log, "y", params)
    conv = convergence(times, states, fig9_section.artifacts["window"], params.stance_time,
                       settings.fig9_duration)
    force_gap = float(np.abs(log["f_leg"][:n] - reference["f_leg"][:n]).max())
    section.details["qp_crosscheck"] = {
        "scenario": "fig9_force_y", "status": result.summary["status"],
        "max_com_distance_to_projection_mm": gap * 1e3,
        "max_leg_force_difference_N": force_gap,
        "limit_cycle_y_mm": {k: conv[f"{k}_mm"] for k in ("before", "during", "after")},
        "qp_status_counts": {int(k): int(v) for k, v in zip(*np.unique(log["qp_status"],
                                                                         return_counts=True))},
    }
    cross = section.details["qp_crosscheck"]
    section.metrics["qp_crosscheck_com_gap_mm"] = metric(
        cross["max_com_distance_to_projection_mm"], None, "mm", "Fig. 9 (QP)",
        "largest CoM distance between the QP run and the projection run of Fig. 9 (force in y)",
        f"QP run {cross['status']}; largest leg-force difference {force_gap:.2g} N; successive "
        "same-leg distances at the end of each phase "
        + ", ".join(f"{k} {v:.2g} mm" for k, v in cross["limit_cycle_y_mm"].items()) + ".")
