"""Fig. 9: phase plots for a constant -50 N force in x, y and z from 4 s to 8 s of a 12 s run at
1 m/s (scenarios ``fig9_force_x|y|z``), and how fast the motion returns to a limit cycle.

Phase planes: (Delta x, x_dot), (Delta y, y_dot), (z, z_dot), Delta = CoM - joystick position.
Convergence is measured on the Poincare section "touch-down of the same leg" (every second
touch-down, so the sway alternation drops out): the distance between successive section states
s_k = (Delta chi, chi_dot) in the phase plane of the pushed axis,

    d_k = sqrt((Delta chi_k - Delta chi_{k-2})^2 + (T_s (chi_dot_k - chi_dot_{k-2}))^2)   [mm],

velocities weighted by the stance time T_s = 0.15 s (the position a velocity error makes over
one stance).  For z the section fixes z = z_TD, so d_k = T_s |z_dot_TD,k - z_dot_TD,k-2|.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis import touchdown_crossings
from ..config import load_controller
from ..run import RunOptions, simulate
from ..scenario import load_scenario
from ..sim import ForceWindow
from .common import (FLIGHT, PIPELINE, STANCE_PUSHED, STANCE_QUIET, Section, Settings, metric,
                     save_figure, setup_matplotlib, step)

AXES = ("x", "y", "z")
CONVERGED_MM = 1.0  # successive-state distance below which a phase counts as on its cycle


def scenario_for(axis: str | None, settings: Settings):
    """The Fig. 9 scenario of ``axis`` (None: the same run without the push)."""
    scenario = load_scenario(f"fig9_force_{axis or 'x'}")
    if settings.quick or scenario.duration != settings.fig9_duration:
        i = AXES.index(axis or "x")
        force = [0.0, 0.0, 0.0]
        force[i] = -settings.fig9_force
        scenario = scenario.with_overrides(
            duration=settings.fig9_duration,
            pushes=(ForceWindow(tuple(force), *settings.fig9_push),))
    if axis is None:
        scenario = scenario.with_overrides(pushes=(), name="fig9_unperturbed")
    return scenario


def phase_coordinates(log: dict, axis: str) -> tuple[np.ndarray, np.ndarray]:
    """(position, velocity) of the phase plane of ``axis`` over the log."""
    i = AXES.index(axis)
    vel = log["com_vel"][:, i]
    if axis == "z":
        return log["com_pos"][:, 2], vel
    return log["com_pos"][:, i] - log["joystick_pos"][:, i], vel


def section_states(log: dict, axis: str, params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Touch-down times [s], legs and phase-plane states (n, 2) of ``axis`` on the section."""
    crossings = touchdown_crossings(log, params.z_floor + params.touchdown_height, params.gravity)
    i = AXES.index(axis)
    states = []
    for c in crossings:
        pos = c.pos[2] if axis == "z" else c.pos[i] - c.joystick_pos[i]
        states.append((pos, c.vel[i]))
    return (np.array([c.t for c in crossings]), np.array([c.leg for c in crossings]),
            np.array(states).reshape(-1, 2))


def state_distance(a: np.ndarray, b: np.ndarray, stance_time: float) -> np.ndarray:
    """Phase-plane distance [m] of the module docstring."""
    diff = np.asarray(a) - np.asarray(b)
    return np.hypot(diff[..., 0], stance_time * diff[..., 1])


def last_state(times: np.ndarray, legs: np.ndarray, states: np.ndarray, before: float,
               leg: int | None = None) -> tuple[int, np.ndarray]:
    """Leg and state of the last section crossing before ``before`` [s] (of ``leg`` if given)."""
    mask = times < before
    if leg is not None:
        mask &= legs == leg
    k = np.flatnonzero(mask)[-1]
    return int(legs[k]), states[k]


def convergence(times: np.ndarray, states: np.ndarray, window: tuple[float, float],
                stance_time: float, end: float) -> dict:
    """Successive same-leg distances d_k and per-phase summaries (before / during / after)."""
    d = state_distance(states[2:], states[:-2], stance_time)
    t_k, t_prev = times[2:], times[:-2]
    bounds = {"before": (0.0, window[0]), "during": window, "after": (window[1], end)}
    out: dict = {"t": t_k, "d": d}
    for name, (lo, hi) in bounds.items():
        inside = (t_prev >= lo) & (t_k < hi)
        values = d[inside]
        out[f"{name}_mm"] = float(values[-1]) * 1e3 if len(values) else float("nan")
        # time from the phase start to the touch-down from which d stays below the threshold
        settle = float("nan")
        if len(values) and values[-1] * 1e3 < CONVERGED_MM:
            above = np.flatnonzero(values * 1e3 >= CONVERGED_MM)
            first_ok = 0 if len(above) == 0 else above[-1] + 1
            settle = float(t_k[inside][first_ok] - lo)
        out[f"{name}_settle_s"] = settle
        # asymptotic contraction per step: median ratio of successive distances at the phase's end
        tail = values[-5:]
        ratios = tail[1:] / tail[:-1] if len(tail) > 1 and np.all(tail[:-1] > 0) else np.array([])
        out[f"{name}_contraction"] = float(np.median(ratios)) if len(ratios) else float("nan")
    return out


def run(settings: Settings, out_dir: Path, progress=None) -> Section:
    params = load_controller("paper").template
    T = params.stance_time
    logs = {}
    labels = [(None, "fig9 unperturbed")] + [(a, f"fig9 force {a}") for a in AXES]
    for axis, label in labels:
        logs[axis] = step(progress, label, lambda axis=axis: simulate(
            "paper", scenario_for(axis, settings), RunOptions(tracker=PIPELINE)))
    section = Section()
    window = scenario_for("x", settings).pushes[0]
    window = (window.start, window.end)
    quiet = logs[None].log
    headline, detail = {}, {}
    convergences = {}
    for axis in AXES:
        result = logs[axis]
        times, legs, states = section_states(result.log, axis, params)
        conv = convergence(times, states, window, T, settings.fig9_duration)
        convergences[axis] = conv
        q_times, q_legs, q_states = section_states(quiet, axis, params)
        end = settings.fig9_duration + 1.0
        leg_end, state_end = last_state(times, legs, states, end)
        to_quiet = float(state_distance(state_end, last_state(q_times, q_legs, q_states, end,
                                                              leg_end)[1], T)) * 1e3
        leg_push, state_push = last_state(times, legs, states, window[1])
        offset = float(state_distance(state_push, last_state(q_times, q_legs, q_states, window[1],
                                                             leg_push)[1], T)) * 1e3
        detail[axis] = {
            "status": result.summary["status"],
            "before_mm": conv["before_mm"], "during_mm": conv["during_mm"],
            "after_mm": conv["after_mm"],
            "during_settle_s": conv["during_settle_s"], "after_settle_s": conv["after_settle_s"],
            "after_contraction_per_step": conv["after_contraction"],
            "final_to_unperturbed_mm": to_quiet,
            "pushed_cycle_offset_mm": offset,
        }
        headline[axis] = max(conv["before_mm"], conv["during_mm"], conv["after_mm"])
    section.details = {"per_axis": detail, "converged_threshold_mm": CONVERGED_MM,
                       "section": "touch-down of the same leg",
                       "distance": "sqrt(dpos^2 + (T_s dvel)^2)"}
    settle = [detail[a][k] for a in AXES for k in ("during_settle_s", "after_settle_s")]
    settle_txt = (f"below {CONVERGED_MM:g} mm within {max(settle):.2f} s of the push's start and end"
                  if all(math.isfinite(s) for s in settle) else "not every phase settles below "
                  f"{CONVERGED_MM:g} mm")
    section.metrics["limit_cycle_distance_mm"] = metric(
        headline, None, "mm", "Fig. 9",
        "per pushed axis, the largest of the distances between the last two same-leg touch-down "
        "states at the end of each phase (before, during, after the push), phase-plane distance "
        "sqrt(d_pos^2 + (T_s d_vel)^2)",
        "The paper: 'very quickly converges to corresponding limit cycles' (no number). Ours: "
        f"successive distances {settle_txt}; final distance to the unperturbed cycle "
        + ", ".join(f"{a} {detail[a]['final_to_unperturbed_mm']:.2g} mm" for a in AXES)
        + "; the pushed cycles lie "
        + ", ".join(f"{a} {detail[a]['pushed_cycle_offset_mm']:.0f} mm" for a in AXES)
        + " from the unperturbed one. The touch-down position (a boundary condition, (18)) is "
        "dead-beat; the touch-down velocity is not a boundary condition and its error shrinks by "
        "a factor of about "
        + ", ".join(f"{detail[a]['after_contraction_per_step']:.2f} ({a})" for a in AXES)
        + " per step after the release, the same with the template's force unprojected.")
    section.artifacts["logs"] = {a: logs[a].log for a in AXES}
    section.artifacts["window"] = window
    section.figures.append(plot({a: logs[a].log for a in AXES}, convergences, window, out_dir))
    return section


def _colors(log: dict) -> list:
    pushed = np.any(log["f_ext"] != 0.0, axis=1)
    stance = log["phase"] == 1
    return [STANCE_PUSHED if s and p else STANCE_QUIET if s else FLIGHT
            for s, p in zip(stance[:-1], pushed[:-1])]


def plot(logs: dict, convergences: dict, window: tuple[float, float], out_dir: Path) -> Path:
    plt = setup_matplotlib()
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    fig, axes = plt.subplots(3, 2, figsize=(10.0, 10.0), gridspec_kw={"width_ratios": [1.4, 1.0]})
    names = {"x": ("$\\Delta x$ [m]", "$\\dot x$ [m/s]"), "y": ("$\\Delta y$ [m]", "$\\dot y$ [m/s]"),
             "z": ("$z$ [m]", "$\\dot z$ [m/s]")}
    for row, axis in enumerate(AXES):
        log = logs[axis]
        pos, vel = phase_coordinates(log, axis)
        pts = np.column_stack((pos, vel))
        segments = np.stack((pts[:-1], pts[1:]), axis=1)
        ax = axes[row, 0]
        ax.add_collection(LineCollection(segments, colors=_colors(log), linewidths=0.7))
        ax.plot(pos[0], vel[0], "*", color="k", ms=11, zorder=5)
        ax.autoscale()
        ax.set_xlabel(names[axis][0])
        ax.set_ylabel(names[axis][1])
        ax.set_title(f"-50 N in {axis} from {window[0]:g} s to {window[1]:g} s")
        conv = convergences[axis]
        ax2 = axes[row, 1]
        d_mm = np.maximum(conv["d"] * 1e3, 1e-6)
        ax2.semilogy(conv["t"], d_mm, "o-", color="k", ms=3, lw=0.8)
        ax2.axvspan(*window, color=STANCE_PUSHED, alpha=0.12, lw=0)
        ax2.axhline(CONVERGED_MM, color="0.4", ls=":", lw=0.8)
        ax2.set_xlabel("touch-down time [s]")
        ax2.set_ylabel("successive same-leg TD\nstate distance [mm]")
        ax2.set_ylim(1e-6 * 0.5, None)
    handles = [Line2D([], [], color=STANCE_QUIET, label="stance, perturbation inactive"),
               Line2D([], [], color=STANCE_PUSHED, label="stance, perturbation active"),
               Line2D([], [], color=FLIGHT, label="flight"),
               Line2D([], [], marker="*", color="k", ls="none", ms=10, label="initial state")]
    axes[0, 0].legend(handles=handles, loc="best")
    axes[0, 1].set_title("convergence to the limit cycles (shaded: push)")
    fig.suptitle("Fig. 9: robustness against constant external forces (projection (29))")
    fig.tight_layout()
    return save_figure(fig, out_dir, "fig9_phase_plots.png")
