"""Fig. 12: deviation of the force intersection point (CMP) from the mean intersection point (the
stance foot) without the projection (29) (tracker "direct"), from rest then at 2 m/s, T_s = 0.15 s.

CMP of each tick: the ground intersection of the line of the tick's leg force through the CoM
at mid-tick (the force is held over the tick).  Deviation: CMP - stance foot.  "Range of
deviation" of a stance: max - min of the deviation along x and along y; the headline is the
larger of the two (x in the first stance, y - the sway - in steady running).  Cross-check: the
same range from the stance's polynomials (fitted to the logged CoM, which follows the plan to
rounding without the projection) with the exact CMP limits at the stance ends
(:func:`bid_wbc.template.horizontal.cmp_trajectory`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis import cmp_points, phase_intervals
from ..config import load_controller
from ..template.horizontal import cmp_trajectory
from ..template.polynomials import position_rows
from .common import (AXIS_COLORS, Section, Settings, agreement, constant_run, metric, save_figure,
                     setup_matplotlib)


def stance_deviations(log: dict, z_floor: float) -> list[dict]:
    """Per complete stance: t_s [s], deviation (n, 2) [m] of the CMP from the stance foot."""
    mid = dict(log)
    pos = log["com_pos"].copy()
    pos[:-1] = 0.5 * (pos[:-1] + pos[1:])
    mid["com_pos"] = pos
    cmp = cmp_points(mid, z_floor, force="f_leg")
    out = []
    for a, b in phase_intervals(log["phase"], 1):
        if b >= len(log["t"]):
            continue
        leg = int(log["stance_leg"][a])
        foot = log["foot_pos"][a, leg, :2]
        out.append({"t": float(log["t"][a]), "t_s": log["t_stance"][a:b], "dev": cmp[a:b] - foot,
                    "foot": foot, "start": a, "stop": b})
    return out


def ranges(dev: np.ndarray) -> dict:
    ptp = np.ptp(dev, axis=0)
    return {"x_mm": float(ptp[0]) * 1e3, "y_mm": float(ptp[1]) * 1e3,
            "range_mm": float(ptp.max()) * 1e3,
            "max_abs_mm": float(np.linalg.norm(dev, axis=1).max()) * 1e3}


def planned_range(log: dict, stance: dict, stance_time: float, z_floor: float) -> float:
    """Range [mm] of the exact CMP of the stance polynomials fitted to the logged CoM."""
    a, b = stance["start"], stance["stop"]
    times = log["t_stance"][a:b + 1].copy()
    times[-1] = stance_time
    rows = position_rows(times)
    coeffs = np.linalg.lstsq(rows, log["com_pos"][a:b + 1], rcond=None)[0].T  # (3, 6)
    dense = np.linspace(0.0, stance_time, 601)
    dev = cmp_trajectory(coeffs, dense, stance_time, z_floor) - stance["foot"]
    return float(np.ptp(dev, axis=0).max()) * 1e3


def run(settings: Settings, out_dir: Path) -> Section:
    params = load_controller("paper").template
    result = constant_run(settings.fig12_speed, settings.fig12_duration, tracker="direct")
    log = result.log
    stances = stance_deviations(log, params.z_floor)
    first, steady = ranges(stances[0]["dev"]), ranges(stances[-1]["dev"])
    first_plan = planned_range(log, stances[0], params.stance_time, params.z_floor)
    steady_plan = planned_range(log, stances[-1], params.stance_time, params.z_floor)
    section = Section()
    section.details = {"status": result.summary["status"], "stances": len(stances),
                       "first": first, "steady": steady,
                       "first_from_plan_mm": first_plan, "steady_from_plan_mm": steady_plan,
                       "per_stance_range_mm": [ranges(s["dev"])["range_mm"] for s in stances]}
    definition = ("max - min of the CMP deviation from the stance foot within the stance, the larger "
                  "of the x and y ranges; tracker 'direct' (no (29)), "
                  f"{settings.fig12_speed:g} m/s from rest")
    section.metrics["cmp_first_stance_mm"] = metric(
        first["range_mm"], 22.0, "mm", "Fig. 12", definition + "; first stance",
        f"x range {first['x_mm']:.1f} mm, y range {first['y_mm']:.1f} mm (from the fitted plan "
        f"with the exact stance-end limits: {first_plan:.1f} mm); {agreement(first['range_mm'], 22.0)} "
        f"the paper; the independent implementation measured 21.6 mm.", reference=21.6)
    section.metrics["cmp_steady_mm"] = metric(
        steady["range_mm"], 6.0, "mm", "Fig. 12", definition + "; last complete stance",
        f"x range {steady['x_mm']:.1f} mm, y range {steady['y_mm']:.1f} mm (fitted plan: "
        f"{steady_plan:.1f} mm); {agreement(steady['range_mm'], 6.0, 0.15)} the paper. "
        f"Our x range {agreement(steady['x_mm'], 4.2)} the independent implementation's 4.2 mm; "
        "the paper does not say along which axis it measured, and in steady running the y range "
        "(the sway) is the larger one.",
        reference=4.2)
    section.figures.append(plot(stances, settings, out_dir))
    return section


def plot(stances: list[dict], settings: Settings, out_dir: Path) -> Path:
    plt = setup_matplotlib()
    fig, ax = plt.subplots(figsize=(9.0, 4.2))
    offset = 0.0
    for i, s in enumerate(stances):
        t = (offset + s["t_s"]) * 1e3
        for j, name in enumerate("xy"):
            ax.plot(t, s["dev"][:, j] * 1e3, color=AXIS_COLORS[name],
                    label=f"$\\chi_{{int}} - \\bar\\chi_{{int}}$, {name}" if i == 0 else None)
        offset += float(s["t_s"][-1]) + 1e-3
        ax.axvline(offset * 1e3, color="0.7", lw=0.6)
    ax.set_xlabel("stance time, stance phases pieced together [ms]")
    ax.set_ylabel("CMP deviation from the foot [mm]")
    ax.set_title(f"Fig. 12: CMP deviation without the projection (29), from rest then "
                 f"{settings.fig12_speed:g} m/s ($T_s$ = 150 ms)")
    ax.legend(loc="upper right")
    return save_figure(fig, out_dir, "fig12_cmp_deviation.png")
