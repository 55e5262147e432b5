"""Fig. 7: leg-force profiles while accelerating forward, then backward, then running periodically
on the spot (scenario ``fig7_accelerate``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis import phase_intervals
from ..run import RunOptions, simulate
from ..scenario import load_scenario
from .common import AXIS_COLORS, PIPELINE, Section, Settings, metric, save_figure, setup_matplotlib


def stance_profile_change(log: dict) -> float:
    """Largest difference [N] between the leg-force profiles of the last two stances of the same
    leg (0 on a periodic gait); NaN with fewer than three complete stances."""
    stances = [iv for iv in phase_intervals(log["phase"], 1) if iv.stop < len(log["t"])]
    if len(stances) < 3:
        return float("nan")
    (a0, b0), (a1, b1) = stances[-3], stances[-1]
    n = min(b0 - a0, b1 - a1)
    return float(np.abs(log["f_leg"][a1:a1 + n] - log["f_leg"][a0:a0 + n]).max())


def run(settings: Settings, out_dir: Path) -> Section:
    scenario = load_scenario("fig7_accelerate")
    if settings.fig7_duration is not None:
        scenario = scenario.with_overrides(duration=settings.fig7_duration)
    result = simulate("paper", scenario, RunOptions(tracker=PIPELINE))
    log = result.log
    section = Section()
    change = stance_profile_change(log)
    f_leg = log["f_leg"]
    section.details = {
        "status": result.summary["status"], "reason": result.summary["reason"],
        "steps": result.summary["steps"],
        "peak_leg_force_N": float(np.linalg.norm(f_leg, axis=1).max()),
        "peak_fx_forward_N": float(f_leg[:, 0].max()),
        "peak_fx_backward_N": float(f_leg[:, 0].min()),
        "peak_fz_N": float(f_leg[:, 2].max()),
        "last_stance_profile_change_N": change,
    }
    section.metrics["fig7_periodic_force_change_N"] = metric(
        change, None, "N", "Fig. 7",
        "largest difference between the leg-force profiles of the last two stances of the same "
        "leg (0 = periodic gait)",
        f"The run {'completes' if result.summary['status'] == 'ok' else 'FALLS'}; the paper shows "
        "the profiles only. Peak |F_leg| "
        f"{section.details['peak_leg_force_N']:.0f} N, F_x from "
        f"{section.details['peak_fx_backward_N']:.0f} to {section.details['peak_fx_forward_N']:.0f} N. "
        "The gait approaches its periodic orbit geometrically after the input stops changing "
        "(the touch-down velocity is no boundary condition, see Fig. 9), so the last profiles "
        "still differ slightly.")
    section.figures.append(plot(log, out_dir))
    return section


def plot(log: dict, out_dir: Path) -> Path:
    plt = setup_matplotlib()
    t = log["t"]
    fig, axes = plt.subplots(4, 1, figsize=(8.0, 7.2), sharex=True,
                             gridspec_kw={"height_ratios": [1.0, 1.3, 1.3, 1.3]})
    axes[0].plot(t, log["cmd_vel"][:, 0], color="k", ls="--", label="joystick $\\dot x$")
    axes[0].plot(t, log["com_vel"][:, 0], color="tab:purple", lw=0.9, label="CoM $\\dot x$")
    axes[0].set_ylabel("velocity [m/s]")
    axes[0].legend(loc="lower left", ncol=2)
    for ax, i, name in zip(axes[1:], range(3), "xyz"):
        ax.plot(t, log["f_leg"][:, i], color=AXIS_COLORS[name], lw=0.8)
        ax.set_ylabel(f"$F_{{leg,{name}}}$ [N]")
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("Fig. 7: leg force while accelerating forward, then backward, then running "
                      "on the spot (projection (29))")
    return save_figure(fig, out_dir, "fig7_force_profiles.png")
