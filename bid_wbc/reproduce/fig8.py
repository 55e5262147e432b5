"""Fig. 8: tracking of a varying joystick input with turning (scenario ``fig8_joystick``).

Position error: at every touch-down the CoM is meant to be at the joystick's nominal position
plus the sway offset towards the touching-down leg (the boundary condition (18), Sec. III-G);
we measure |CoM_TD - target| with :func:`bid_wbc.analysis.sway_target`.  Heading error: over
each pair of steps (touch-down to touch-down of the same leg, so the sway cancels) the direction
of the CoM displacement against the direction of the joystick's nominal displacement.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis import sway_target, touchdown_crossings
from ..config import load_controller
from ..run import RunOptions, simulate
from ..scenario import load_scenario
from .common import PIPELINE, Section, Settings, metric, save_figure, setup_matplotlib

MIN_PAIR_DISTANCE = 0.3  # [m] joystick displacement below which a heading is not defined


def tracking_errors(log: dict, params) -> dict:
    """Touch-down position errors [m] and two-step heading errors [rad], with their times."""
    crossings = touchdown_crossings(log, params.z_floor + params.touchdown_height, params.gravity)
    t = log["t"]
    cmd = np.column_stack((log["cmd_vel"], log["cmd_yaw_rate"]))
    times, errors, changing = [], [], []
    prev_t = 0.0
    for c in crossings:
        err = c.pos[:2] - sway_target(c, params.sway_offset)
        window = cmd[(t >= prev_t - 1e-9) & (t <= c.t)]
        times.append(c.t)
        errors.append(err)
        changing.append(bool(len(window) and np.ptp(window, axis=0).max() > 1e-9))
        prev_t = c.t
    heading_t, heading_err = [], []
    for a, b in zip(crossings[:-2], crossings[2:]):
        d_com = b.pos[:2] - a.pos[:2]
        d_joy = b.joystick_pos - a.joystick_pos
        if np.linalg.norm(d_joy) < MIN_PAIR_DISTANCE:
            continue
        angle = math.atan2(d_joy[0] * d_com[1] - d_joy[1] * d_com[0], d_joy @ d_com)
        heading_t.append(b.t)
        heading_err.append(angle)
    return {"t": np.array(times), "error": np.array(errors).reshape(-1, 2),
            "changing": np.array(changing, dtype=bool), "heading_t": np.array(heading_t),
            "heading_error": np.array(heading_err), "crossings": crossings}


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values ** 2))) if len(values) else float("nan")


def run(settings: Settings, out_dir: Path) -> Section:
    params = load_controller("paper").template
    scenario = load_scenario("fig8_joystick")
    if settings.fig8_duration is not None:
        scenario = scenario.with_overrides(duration=settings.fig8_duration)
    result = simulate("paper", scenario, RunOptions(tracker=PIPELINE))
    log = result.log
    track = tracking_errors(log, params)
    norm = np.linalg.norm(track["error"], axis=1)
    const = norm[~track["changing"]]
    varying = norm[track["changing"]]
    heading = np.degrees(np.abs(track["heading_error"]))
    section = Section()
    section.details = {
        "status": result.summary["status"], "touchdowns": int(len(norm)),
        "td_error_rms_mm": _rms(norm) * 1e3, "td_error_max_mm": float(norm.max()) * 1e3,
        "td_error_constant_input_rms_mm": _rms(const) * 1e3,
        "td_error_constant_input_max_mm": float(const.max()) * 1e3 if len(const) else float("nan"),
        "td_error_changing_input_rms_mm": _rms(varying) * 1e3,
        "td_error_changing_input_max_mm": float(varying.max()) * 1e3 if len(varying) else float("nan"),
        "touchdowns_constant_input": int(len(const)),
        "heading_error_rms_deg": _rms(heading), "heading_error_max_deg": float(heading.max())
        if len(heading) else float("nan"),
    }
    d = section.details
    section.metrics["fig8_td_position_error_rms_mm"] = metric(
        d["td_error_rms_mm"], None, "mm", "Fig. 8",
        "RMS over all touch-downs of |CoM_TD - (joystick position + sway offset)|",
        f"Paper: 'very accurate', larger while the input changes. Ours: max {d['td_error_max_mm']:.0f} mm; "
        f"RMS {d['td_error_changing_input_rms_mm']:.0f} mm over the {len(varying)} touch-downs whose "
        "preceding step saw a changing input"
        + (f", {d['td_error_constant_input_rms_mm']:.1f} mm over the {len(const)} with a constant input"
           if len(const) else "")
        + ": the steering extrapolates constant commands (Sec. III-G), as the paper says.")
    section.metrics["fig8_heading_error_rms_deg"] = metric(
        d["heading_error_rms_deg"], None, "deg", "Fig. 8",
        "RMS angle between the CoM's and the joystick's displacement over each two steps "
        f"(touch-down to touch-down of the same leg; pairs with a joystick displacement >= {MIN_PAIR_DISTANCE} m)",
        f"max {d['heading_error_max_deg']:.1f} deg")
    section.figures.append(plot(log, track, params, out_dir))
    return section


def plot(log: dict, track: dict, params, out_dir: Path) -> Path:
    plt = setup_matplotlib()
    t = log["t"]
    fig = plt.figure(figsize=(10.5, 8.5))
    grid = fig.add_gridspec(4, 2, width_ratios=[1.0, 1.3], height_ratios=[1.0, 1.0, 0.7, 1.0])
    top = fig.add_subplot(grid[:, 0])
    targets = np.array([sway_target(c, params.sway_offset) for c in track["crossings"]])
    top.plot(log["joystick_pos"][:, 0], log["joystick_pos"][:, 1], "k--", lw=1.0,
             label="joystick nominal path")
    top.plot(log["com_pos"][:, 0], log["com_pos"][:, 1], color="tab:purple", lw=0.9, label="CoM")
    if len(targets):
        top.plot(targets[:, 0], targets[:, 1], "o", mfc="none", color="tab:orange", ms=4,
                 label="touch-down targets (with sway)")
        tds = np.array([c.pos[:2] for c in track["crossings"]])
        top.plot(tds[:, 0], tds[:, 1], ".", color="tab:purple", ms=3, label="CoM at touch-down")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.legend(loc="best")
    top.set_title("top view")

    ax_pos = fig.add_subplot(grid[0, 1])
    ax_pos.plot(t, log["joystick_pos"][:, 0], "k--", lw=1.0, label="joystick x, y")
    ax_pos.plot(t, log["joystick_pos"][:, 1], "k--", lw=1.0)
    ax_pos.plot(t, log["com_pos"][:, 0], color="tab:blue", lw=0.9, label="CoM x")
    ax_pos.plot(t, log["com_pos"][:, 1], color="tab:orange", lw=0.9, label="CoM y")
    ax_pos.set_ylabel("position [m]")
    ax_pos.legend(loc="upper left", ncol=3)

    ax_head = fig.add_subplot(grid[1, 1], sharex=ax_pos)
    cmd = log["cmd_vel"]
    moving = np.linalg.norm(cmd, axis=1) > 0.05
    path_dir = np.where(moving, log["joystick_yaw"] + np.arctan2(cmd[:, 1], cmd[:, 0]), np.nan)
    ax_head.plot(t, np.degrees(log["joystick_yaw"]), color="0.5", lw=1.0,
                 label="joystick heading $\\varphi$")
    ax_head.plot(t, np.degrees(path_dir), "k--", lw=1.0, label="joystick path direction")
    if len(track["heading_t"]):
        pair_dir = []
        for c0, c1 in zip(track["crossings"][:-2], track["crossings"][2:]):
            d_joy = c1.joystick_pos - c0.joystick_pos
            if np.linalg.norm(d_joy) >= MIN_PAIR_DISTANCE:
                d = c1.pos[:2] - c0.pos[:2]
                pair_dir.append(math.degrees(math.atan2(d[1], d[0])))
        ax_head.plot(track["heading_t"], np.degrees(np.unwrap(np.radians(pair_dir))), "o",
                     color="tab:purple", ms=3, label="CoM heading (two-step displacement)")
    ax_head.set_ylabel("heading [deg]")
    ax_head.legend(loc="lower right", fontsize=7)

    ax_cmd = fig.add_subplot(grid[2, 1], sharex=ax_pos)
    ax_cmd.plot(t, cmd[:, 0], color="tab:blue", lw=1.0, label="$\\dot x_{joy}$ [m/s]")
    ax_cmd.plot(t, cmd[:, 1], color="tab:orange", lw=1.0, label="$\\dot y_{joy}$ [m/s]")
    ax_cmd.plot(t, log["cmd_yaw_rate"], color="k", lw=1.0, ls="--",
                label="$\\dot\\varphi_{joy}$ [rad/s]")
    ax_cmd.set_ylabel("joystick input")
    ax_cmd.legend(loc="upper right", ncol=3, fontsize=7)

    ax_err = fig.add_subplot(grid[3, 1], sharex=ax_pos)
    norm = np.linalg.norm(track["error"], axis=1) * 1e3
    ch = track["changing"]
    ax_err.plot(track["t"][ch], norm[ch], "o", color="tab:red", ms=4,
                label="input changed during the step before")
    ax_err.plot(track["t"][~ch], norm[~ch], "o", color="tab:green", ms=4, label="input constant")
    ax_err.set_ylabel("|CoM$_{TD}$ - target| [mm]")
    ax_err.set_xlabel("time [s]")
    ax_err.legend(loc="upper right", fontsize=7)
    for ax in (ax_pos, ax_head, ax_cmd):
        ax.tick_params(labelbottom=False)
    fig.suptitle("Fig. 8: joystick tracking (varying input with turning, projection (29))")
    fig.tight_layout()
    return save_figure(fig, out_dir, "fig8_joystick_tracking.png")
