"""The figures of the multibody comparison (matplotlib): per scenario the CoM paths
(:func:`plot_paths`), the per-touch-down errors (:func:`plot_steps`), the leg force of a few
stances (:func:`plot_forces`) and the biped's torques, ground forces and torso angles
(:func:`plot_biped`).  Each writes one PNG and returns its path.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ...analysis import phase_intervals
from ...run import RunResult
from ...scenario import Scenario
from ..common import save_figure, setup_matplotlib
from .experiments import RUNS, ScenarioSpec
from .metrics import SKIP, torso_angles, wrap

__all__ = ["COLORS", "FORCE_STANCES", "in_words", "plot_paths", "plot_steps", "plot_forces",
           "plot_biped"]

COLORS = {"point_mass": "tab:blue", "point_mass_biped_template": "tab:cyan",
          "point_mass_direct": "tab:green", "biped3d": "tab:red"}
"""Line colour of each run of :data:`~.experiments.RUNS`."""
FORCE_STANCES = 3
"""Stances shown by the force figures."""
_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine")


def in_words(n: int) -> str:
    """``n`` in words below ten ("three"), else in digits."""
    return _WORDS[n] if 0 <= n < len(_WORDS) else str(n)


def _push_span(ax, scenario: Scenario) -> None:
    """The pushes of ``scenario`` as orange bands on ``ax``."""
    for push in scenario.pushes:
        ax.axvspan(push.start, push.end, color="tab:orange", alpha=0.2, lw=0)


def plot_paths(spec: ScenarioSpec, scenario: Scenario, results: dict, out: Path) -> Path:
    """Top view of the CoM paths with the feet at touch-down, and the CoM height over time."""
    plt = setup_matplotlib()
    fig, (top, height) = plt.subplots(2, 1, figsize=(9.0, 7.0),
                                      gridspec_kw={"height_ratios": [1.6, 1.0]})
    for key, label in RUNS:
        if key == "point_mass_direct":  # within a few mm of the QP run with the same template
            continue
        log = results[key].log
        c = COLORS[key]
        top.plot(log["com_pos"][:, 0], log["com_pos"][:, 1], color=c, lw=1.0, label=f"CoM, {label}")
        feet = [(log["foot_pos"][p.start, log["stance_leg"][p.start], :2])
                for p in phase_intervals(log["phase"], 1) if log["stance_leg"][p.start] >= 0]
        if feet:
            feet = np.array(feet)
            top.plot(feet[:, 0], feet[:, 1], ls="none", marker="x" if key == "biped3d" else "o",
                     ms=4, mfc="none", color=c, label=f"feet at touch-down, {label}")
        height.plot(log["t"], log["com_pos"][:, 2], color=c, lw=0.9, label=label)
    j = results["point_mass"].log["joystick_pos"]
    top.plot(j[:, 0], j[:, 1], color="0.5", ls="--", lw=0.8, label="joystick path")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    if spec.key.startswith("turn"):
        top.set_aspect("equal", adjustable="datalim")
    top.legend(loc="best", ncol=2, fontsize=7)
    top.set_title(f"{spec.title}: CoM paths (top view) and foot placements")
    _push_span(height, scenario)
    height.set_xlabel("time [s]")
    height.set_ylabel("CoM height z [m]")
    height.legend(loc="lower right", ncol=3)
    fall = results["biped3d"].summary
    if fall["status"] != "ok":
        height.set_title(f"biped3d fell: {fall['reason']}", fontsize=8, color="tab:red")
    return save_figure(fig, out, f"{spec.key}_paths.png")


def plot_steps(spec: ScenarioSpec, scenario: Scenario, results: dict, records: dict,
               out: Path) -> Path:
    """Per touch-down: CoM touch-down error (at the first stance tick and at the z_TD crossing
    of the flight), stance-foot error, force tracking per stance."""
    plt = setup_matplotlib()
    fig, axes = plt.subplots(4, 1, figsize=(9.0, 9.5), sharex=True)
    floor = 1e-12  # [m]; the unprojected point mass reaches round-off
    for key, label in RUNS:
        rec = records[key]
        c = COLORS[key]
        tt = rec["t"][SKIP:]
        style = dict(ms=3, lw=0.7, color=c, label=label)
        axes[0].semilogy(tt, np.maximum(np.linalg.norm(rec["td_err"][SKIP:], axis=1), floor) * 1e3,
                         "o-", **style)
        axes[1].semilogy(tt, np.maximum(np.linalg.norm(rec["ballistic_err"][SKIP:], axis=1),
                                        floor) * 1e3, "o-", **style)
        axes[2].semilogy(tt, np.maximum(np.linalg.norm(rec["foot_err"][SKIP:], axis=1), floor) * 1e3,
                         "o-", **style)
        ok = rec["complete"][SKIP:]
        if key != "point_mass_direct":  # applies f_leg_des exactly: 0
            axes[3].semilogy(tt[ok], np.maximum(rec["force_meas"][SKIP:][ok], 1e-12) * 100, "o-",
                             ms=3, lw=0.7, color=c,
                             label=f"{label}: applied" + (" (MuJoCo)" if key == "biped3d" else ""))
        if key == "biped3d":
            axes[3].semilogy(tt[ok], np.maximum(rec["force_qp"][SKIP:][ok], 1e-12) * 100, "s:",
                             ms=3, lw=0.7, color="tab:purple", label="biped3d: QP-planned")
    axes[0].set_ylabel("at the first stance tick\n|CoM - com_td_target| [mm]")
    axes[1].set_ylabel("at the $z_{TD}$ crossing\n(ballistic) [mm]")
    axes[0].set_title(f"{spec.title}: per touch-down (first {SKIP} left out; values below "
                      f"{floor * 1e3:g} mm drawn at it)")
    axes[2].set_ylabel("|stance foot - target| [mm]")
    axes[3].set_ylabel("RMS(F - F_des) / peak [%]")
    axes[3].set_xlabel("touch-down time [s]")
    for ax in axes:
        _push_span(ax, scenario)
    axes[0].legend(loc="center right", fontsize=7)
    axes[3].legend(loc="center right", fontsize=7)
    return save_figure(fig, out, f"{spec.key}_steps.png")


def _window(log: dict, t0: float, n: int = FORCE_STANCES) -> tuple[int, int] | None:
    """Ticks [a, b) of ``n`` stances from ``t0`` (the last ``n`` if none starts after it), with
    20 ticks either side."""
    stances = [p for p in phase_intervals(log["phase"], 1) if log["t"][p.start] >= t0]
    if not stances:
        stances = phase_intervals(log["phase"], 1)[-n:]
    if not stances:
        return None
    stances = stances[:n]
    a = max(stances[0].start - 20, 0)
    b = min(stances[-1].stop + 20, len(log["t"]))
    return a, b


def plot_forces(spec: ScenarioSpec, scenario: Scenario, results: dict, t0: float,
                out: Path) -> Path:
    """:data:`FORCE_STANCES` stances: f_leg_des against the applied force (point mass) and
    against the QP's planned and MuJoCo's measured total ground force (biped)."""
    plt = setup_matplotlib()
    fig, axes = plt.subplots(3, 2, figsize=(10.0, 7.0), sharex="col")
    for col, key in enumerate(("point_mass_biped_template", "biped3d")):
        log = results[key].log
        win = _window(log, t0)
        if win is None:
            continue
        s = slice(*win)
        t = log["t"][s]
        stance = log["phase"][s] == 1
        des = np.where(stance[:, None], log["f_leg_des"][s], np.nan)
        for row, name in enumerate("xyz"):
            ax = axes[row, col]
            if key == "biped3d":
                ax.plot(t, log["foot_force"][s].sum(axis=1)[:, row], color="tab:red", lw=1.0,
                        label="measured (MuJoCo, both feet)")
                ax.plot(t, log["foot_force_qp"][s].sum(axis=1)[:, row], color="tab:purple",
                        lw=1.0, ls="--", label="QP-planned")
            else:
                ax.plot(t, log["f_leg"][s][:, row], color="tab:cyan", lw=2.0, label="applied (QP)")
            ax.plot(t, des[:, row], color="k", lw=0.8, ls=":", label="f_leg_des (template)")
            _push_span(ax, scenario)
            ax.set_ylabel(f"$F_{name}$ [N]")
        axes[0, col].set_title(dict(RUNS)[key])
        axes[-1, col].set_xlabel("time [s]")
    axes[0, 0].legend(loc="best", fontsize=7)
    axes[0, 1].legend(loc="best", fontsize=7)
    fig.suptitle(f"{spec.title}: leg force of {in_words(FORCE_STANCES)} stances", fontsize=10)
    return save_figure(fig, out, f"{spec.key}_forces.png")


def plot_biped(spec: ScenarioSpec, scenario: Scenario, result: RunResult, metrics: dict,
               joints: tuple[str, ...], t0: float, out: Path) -> Path:
    """biped3d: per-joint max |tau| / limit, ground force per foot, torso tilt and heading."""
    plt = setup_matplotlib()
    log = result.log
    fig = plt.figure(figsize=(10.0, 8.0))
    grid = fig.add_gridspec(3, 2, height_ratios=[1.0, 1.0, 1.0])
    ax_tau = fig.add_subplot(grid[0, 0])
    ratio = np.asarray(metrics["torque_ratio_per_joint"], dtype=float)
    ax_tau.bar(range(len(joints)), ratio * 100,
               color=["tab:red" if r >= 0.999 else "tab:gray" for r in ratio])
    ax_tau.set_xticks(range(len(joints)))
    ax_tau.set_xticklabels([j.replace("left_", "L ").replace("right_", "R ") for j in joints],
                           rotation=60, fontsize=7)
    ax_tau.set_ylabel("max |tau| / limit [%]")
    ax_tau.set_ylim(0, 110)
    ax_tau.set_title("joint torques (red: at the limit)")
    ax_f = fig.add_subplot(grid[0, 1])
    win = _window(log, t0)
    if win is not None:
        s = slice(*win)
        for leg, name, c in ((0, "left", "tab:green"), (1, "right", "tab:brown")):
            ax_f.plot(log["t"][s], log["foot_force"][s, leg, 2], color=c, lw=1.0,
                      label=f"{name}: measured")
            ax_f.plot(log["t"][s], log["foot_force_qp"][s, leg, 2], color=c, lw=0.9, ls="--",
                      label=f"{name}: QP")
        _push_span(ax_f, scenario)
    ax_f.set_xlabel("time [s]")
    ax_f.set_ylabel("$F_z$ per foot [N]")
    ax_f.set_title("vertical ground force per foot")
    ax_f.legend(fontsize=7, loc="upper right")
    ax_fy = fig.add_subplot(grid[1, :])
    for leg, name, c in ((0, "left", "tab:green"), (1, "right", "tab:brown")):
        ax_fy.plot(log["t"], log["foot_force"][:, leg, 0], color=c, lw=0.6, label=f"{name} $F_x$")
        ax_fy.plot(log["t"], log["foot_force"][:, leg, 1], color=c, lw=0.6, ls="--",
                   label=f"{name} $F_y$")
    _push_span(ax_fy, scenario)
    ax_fy.set_ylabel("horizontal ground force [N]")
    ax_fy.legend(fontsize=7, ncol=4, loc="upper right")
    ax_fy.set_title("measured horizontal ground force per foot (MuJoCo)")
    ax_a = fig.add_subplot(grid[2, :])
    angles = torso_angles(log)
    if angles is not None:
        tilt, yaw = angles
        heading = wrap(yaw - log["joystick_yaw"])
        ax_a.plot(log["t"], np.degrees(tilt), color="tab:red", lw=0.8, label="tilt [deg]")
        ax_a.plot(log["t"], np.degrees(heading), color="tab:blue", lw=0.8,
                  label="heading error (yaw - joystick yaw) [deg]")
        stances = [p.start for p in phase_intervals(log["phase"], 1)]
        mids, means = [], []
        for a, b in zip(stances[:-2], stances[2:]):
            mids.append(0.5 * (log["t"][a] + log["t"][b - 1]))
            means.append(np.degrees(np.mean(heading[a:b])))
        ax_a.plot(mids, means, "o-", ms=3, color="k", lw=0.8, label="heading error, stride mean")
    _push_span(ax_a, scenario)
    ax_a.set_xlabel("time [s]")
    ax_a.set_ylabel("[deg]")
    ax_a.legend(fontsize=7, ncol=3, loc="upper left")
    ax_a.set_title("torso (base) tilt from vertical and heading error")
    fig.suptitle(f"{spec.title}: biped3d" + ("" if result.summary["status"] == "ok"
                                            else f" (fell: {result.summary['reason']})"),
                 fontsize=10)
    fig.tight_layout()
    return save_figure(fig, out, f"{spec.key}_biped.png")
