"""The same scenarios on the paper's point mass and on the multibody biped (biped3d in MuJoCo).

>>> from bid_wbc.reproduce.multibody import compare_multibody
>>> results = compare_multibody("out/multibody", docs_dir="docs")   # ~1-2 minutes
>>> results["scenarios"]["accelerate_1mps"]["runs"]["biped3d"]["td_error_mean_m"]

Four runs per scenario:

* ``point_mass``: the paper's controller (``controllers/paper.toml``) on the paper's robot (a
  50 kg point mass with massless point feet), tracked by the whole-body QP;
* ``point_mass_biped_template``: the same point mass and QP (``paper.toml``'s ``[wbc]``) with
  the biped's template parameters (``controllers/biped3d.toml``'s ``[template]``: sway offset
  0.03 m instead of 0.06 m, swing height 0.12 m), so that the template plans the same motion as
  for the biped;
* ``point_mass_direct``: that point mass with the template's leg force applied unprojected
  (tracker ``direct``): the template's own dead-beat property, free of the point foot's
  projection (29);
* ``biped3d``: the 50 kg URDF biped in MuJoCo with ``controllers/biped3d.toml``.

Every number is computed from the logs (:func:`stance_records`, :func:`measure`), never from the
planner's own predictions.  Writes ``out_dir/*.png``, ``out_dir/multibody.md`` and
``out_dir/multibody.json``; with ``docs_dir`` also ``docs_dir/multibody.md`` with the images
copied to ``docs_dir/img/multibody/``.
"""
from __future__ import annotations

import datetime
import math
import os
import platform
import re
import shutil
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from ..analysis import phase_intervals
from ..config import ControllerConfig, load_controller
from ..run import RunOptions, RunResult, simulate
from ..scenario import JoystickSchedule, Scenario
from ..sim import ForceWindow
from .common import Progress, plain, save_figure, setup_matplotlib, step
from .table import fmt, write_json

__all__ = ["compare_multibody", "SCENARIOS", "RUNS", "stance_records", "measure",
           "torso_angles", "REQUIRED_RUN_KEYS"]

SKIP = 2
"""First stances left out of the touch-down, slip and force figures (the start from rest)."""
TRIM = 5
"""Ticks left out at each end of a stance for the force-tracking figure (contact ramp, lift-off)."""
EARLY = 0.03
"""The first part of a stance [s] whose planned-force impulse is reported apart."""
ANGLES_AFTER = 2.0
"""Tilt and heading are measured after this time [s] (the acceleration from rest)."""

RUNS = (
    ("point_mass", "point mass (paper)"),
    ("point_mass_biped_template", "point mass, biped's template"),
    ("point_mass_direct", "point mass, biped's template, unprojected"),
    ("biped3d", "biped3d (MuJoCo)"),
)
"""(key, label) of the four runs of every scenario."""
COLORS = {"point_mass": "tab:blue", "point_mass_biped_template": "tab:cyan",
          "point_mass_direct": "tab:green", "biped3d": "tab:red"}
TRACKERS = {"point_mass_direct": "direct"}
"""Runs that do not use the whole-body QP (default tracker: "qp")."""

REQUIRED_RUN_KEYS = (
    "status", "fall_time_s", "steps", "speed_last5_mps", "td_error_mean_m", "td_error_max_m",
    "foot_error_max_m", "slip_max_m", "tilt_max_deg", "heading_error_max_rad",
    "heading_stride_mean_max_rad", "force_tracking_measured", "force_tracking_qp",
    "qp_fallbacks", "torque_ratio_max",
)
"""Keys every run of ``multibody.json`` holds (None where a quantity does not apply)."""


@dataclass(frozen=True)
class ScenarioSpec:
    key: str
    title: str
    description: str
    build: Callable[[bool], Scenario]
    focus: Callable[[bool], float]  # where the force and contact figures look [s]


def _accelerate(speed: float, duration: float, yaw_rate: float = 0.0,
                yaw_start: float = 2.0) -> JoystickSchedule:
    """0 -> ``speed`` [m/s] forward in 2 s, then held; ``yaw_rate`` [rad/s] ramped in over 1 s
    from ``yaw_start`` [s]."""
    if yaw_rate == 0.0:
        frames = [[0.0, 0.0, 0.0, 0.0], [2.0, speed, 0.0, 0.0], [duration, speed, 0.0, 0.0]]
    else:
        frames = [[0.0, 0.0, 0.0, 0.0], [2.0, speed, 0.0, 0.0],
                  [yaw_start, speed, 0.0, 0.0], [yaw_start + 1.0, speed, 0.0, yaw_rate],
                  [duration, speed, 0.0, yaw_rate]]
        frames = [f for i, f in enumerate(frames) if i == 0 or f[0] > frames[i - 1][0]]
    return JoystickSchedule(np.array(frames), "linear")


def _duration(quick: bool) -> float:
    return 3.0 if quick else 12.0


PUSH_FORCE = 50.0  # [N], in +y
PUSH_LENGTH = 0.3  # [s]


def _push_start(quick: bool) -> float:
    return 2.0 if quick else 5.0


SCENARIOS = (
    ScenarioSpec(
        "accelerate_1mps", "(a) 0 -> 1 m/s",
        "joystick 0 -> 1 m/s forward in 2 s (linear), then 1 m/s to the end (12 s)",
        lambda quick: Scenario(duration=_duration(quick),
                               joystick=_accelerate(1.0, _duration(quick)),
                               name="multibody_accelerate_1mps"),
        lambda quick: 2.0 if quick else 8.0),
    ScenarioSpec(
        "accelerate_2mps", "(b) 0 -> 2 m/s",
        "joystick 0 -> 2 m/s forward in 2 s (linear), then 2 m/s to the end (12 s)",
        lambda quick: Scenario(duration=_duration(quick),
                               joystick=_accelerate(2.0, _duration(quick)),
                               name="multibody_accelerate_2mps"),
        lambda quick: 2.0 if quick else 8.0),
    ScenarioSpec(
        "push_50N", "(c) 1 m/s, 50 N lateral push",
        f"as (a), with a {PUSH_FORCE:g} N push to the left (+y) for {PUSH_LENGTH:g} s from 5 s",
        lambda quick: Scenario(duration=_duration(quick),
                               joystick=_accelerate(1.0, _duration(quick)),
                               pushes=(ForceWindow((0.0, PUSH_FORCE, 0.0), _push_start(quick),
                                                   _push_start(quick) + PUSH_LENGTH),),
                               name="multibody_push_50N"),
        lambda quick: _push_start(quick) - 0.2),
    ScenarioSpec(
        "turn_1.5mps_0.5rad", "(d) 1.5 m/s turning at 0.5 rad/s",
        "joystick 0 -> 1.5 m/s in 2 s, yaw rate 0 -> 0.5 rad/s from 2 s to 3 s, then held to "
        "12 s (a full circle of 3 m radius takes 12.6 s)",
        lambda quick: Scenario(duration=_duration(quick),
                               joystick=_accelerate(1.5, _duration(quick), 0.5,
                                                    1.5 if quick else 2.0),
                               name="multibody_turn"),
        lambda quick: 2.0 if quick else 8.0),
)


# ----------------------------------------------------------------------------- runs
def controllers() -> dict[str, ControllerConfig]:
    """The runs' controllers: paper, paper's [wbc] with the biped's template, biped3d."""
    paper = load_controller("paper")
    biped = load_controller("biped3d")
    mixed = ControllerConfig(name="paper_wbc_biped3d_template",
                             template=replace(biped.template, gait="alternating"),
                             wbc=paper.wbc, path=None)
    return {"point_mass": paper, "point_mass_biped_template": mixed,
            "point_mass_direct": mixed, "biped3d": biped}


def run_one(key: str, controller: ControllerConfig, scenario: Scenario) -> RunResult:
    robot = "biped3d" if key == "biped3d" else "point_mass_biped"
    return simulate(controller, scenario, RunOptions(tracker=TRACKERS.get(key, "qp"), robot=robot))


# ----------------------------------------------------------------------------- measures
def torso_angles(log: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """Base tilt (angle of its z axis from vertical) [rad] and unwrapped yaw [rad] from the free
    flyer quaternion ``q[:, 3:7]`` (x, y, z, w); None without ``q``."""
    q = log.get("q")
    if q is None or q.ndim != 2 or q.shape[1] < 7:
        return None
    quat = q[:, 3:7] / np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    x, y, z, w = quat.T
    r22 = 1.0 - 2.0 * (x * x + y * y)
    tilt = np.arccos(np.clip(r22, -1.0, 1.0))
    yaw = np.unwrap(np.arctan2(2.0 * (x * y + z * w), 1.0 - 2.0 * (y * y + z * z)))
    return tilt, yaw


def wrap(angle: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(angle)))


def _rms_rel(err: np.ndarray, ref: np.ndarray) -> float:
    peak = float(np.max(np.linalg.norm(ref, axis=1))) if len(ref) else 0.0
    if peak <= 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum(err * err, axis=1))) / peak)


def stance_records(log: dict, params, mass: float) -> dict[str, np.ndarray]:
    """Per-stance quantities (one entry per stance that starts after tick 0), all from the log.

    ``td_err`` (n, 2): CoM at the first stance tick minus the ``com_td_target`` logged the tick
    before [m]; ``td_height``: CoM height at touch-down minus z_floor + Delta z_TD [m];
    ``ballistic_err`` (n, 2): the ballistic touch-down point at z_TD predicted from the state
    the tick before touch-down, minus ``com_td_target`` (the part of ``td_err`` that the flight
    brought from the previous stance) [m]; ``foot_err`` (n, 2): stance foot at touch-down minus
    the next foot target logged the tick before [m]; ``slip``: largest horizontal travel of the
    stance foot while it is in contact (``foot_contact``; the point mass's foot: the whole
    stance) [m]; ``force_meas`` / ``force_qp``: RMS(applied / QP-planned force - f_leg_des) /
    peak |f_leg_des| over the stance, ``TRIM`` ticks left out at each end; ``*_full``: the
    same over the whole stance; ``impulse_dv`` (n, 3): the integral of applied minus desired
    force over the stance divided by the mass [m/s]; ``impulse_dv_qp`` (n, 3): the same for the
    QP-planned force, ``impulse_dv_qp_early`` over its first ``EARLY`` s; ``flight_dv`` (n, 3): the ground impulse in the flight after the stance (a
    foot still touching after the planned lift-off) / mass [m/s]; ``td_early``: time the CoM
    would still have fallen ballistically from its touch-down state to z_TD [s] (< 0: late).
    """
    t, pos, vel = log["t"], log["com_pos"], log["com_vel"]
    dt = float(t[1] - t[0]) if len(t) > 1 else 1e-3
    z_td = params.z_floor + params.touchdown_height
    g = params.gravity
    multibody = "foot_force" in log
    applied = log["foot_force"].sum(axis=1) if multibody else log["f_leg"]
    planned = log["foot_force_qp"].sum(axis=1) if multibody else log["f_contact"]
    contact = log.get("foot_contact")
    flights = {iv.start: iv for iv in phase_intervals(log["phase"], 0)}
    rec: dict[str, list] = {k: [] for k in (
        "t", "leg", "start", "stop", "complete", "td_err", "td_height", "ballistic_err",
        "foot_err", "slip", "force_meas", "force_qp", "force_meas_full", "force_qp_full",
        "impulse_dv", "impulse_dv_qp", "impulse_dv_qp_early", "flight_dv", "fz_peak",
        "td_early")}
    for a, b in phase_intervals(log["phase"], 1):
        if a == 0:
            continue
        leg = int(log["stance_leg"][a])
        k = a - 1
        rec["t"].append(t[a])
        rec["leg"].append(leg)
        rec["start"].append(a)
        rec["stop"].append(b)
        rec["complete"].append(b < len(t))
        target = log["com_td_target"][k]
        rec["td_err"].append(pos[a, :2] - target[:2])
        rec["td_height"].append(pos[a, 2] - z_td)
        z, zd = pos[k, 2], vel[k, 2]
        disc = zd * zd + 2.0 * g * (z - z_td)
        if disc >= 0:
            tau = (zd + math.sqrt(disc)) / g
            rec["ballistic_err"].append(pos[k, :2] + vel[k, :2] * tau - target[:2])
        else:
            rec["ballistic_err"].append(np.full(2, np.nan))
        z, zd = pos[a, 2], vel[a, 2]
        disc = zd * zd + 2.0 * g * (z - z_td)
        rec["td_early"].append((zd + math.sqrt(disc)) / g if disc >= 0 and zd < 0 else np.nan)
        if leg >= 0:
            rec["foot_err"].append(log["foot_pos"][a, leg, :2] - log["foot_targets"][k, 0, :2])
            feet = log["foot_pos"][a:b, leg, :2]
            if contact is not None:
                feet = feet[contact[a:b, leg].astype(bool)]
            rec["slip"].append(float(np.max(np.linalg.norm(feet - feet[0], axis=1)))
                               if len(feet) > 1 else 0.0)
        else:  # two-foot stance: no single foot target
            rec["foot_err"].append(np.full(2, np.nan))
            rec["slip"].append(np.nan)
        des = log["f_leg_des"][a:b]
        a2, b2 = a + TRIM, b - TRIM
        inner = slice(a2, b2) if b2 > a2 else slice(a, b)
        des_in = log["f_leg_des"][inner]
        rec["force_meas"].append(_rms_rel(applied[inner] - des_in, des_in))
        rec["force_qp"].append(_rms_rel(planned[inner] - des_in, des_in))
        rec["force_meas_full"].append(_rms_rel(applied[a:b] - des, des))
        rec["force_qp_full"].append(_rms_rel(planned[a:b] - des, des))
        rec["impulse_dv"].append((applied[a:b] - des).sum(axis=0) * dt / mass)
        rec["impulse_dv_qp"].append((planned[a:b] - des).sum(axis=0) * dt / mass)
        early = min(b, a + int(round(EARLY / dt)))
        rec["impulse_dv_qp_early"].append((planned[a:early] - des[:early - a]).sum(axis=0)
                                          * dt / mass)
        fl = flights.get(b)
        rec["flight_dv"].append(applied[fl.start:fl.stop].sum(axis=0) * dt / mass
                                if fl is not None else np.zeros(3))
        rec["fz_peak"].append(float(des[:, 2].max()) if len(des) else 0.0)
    out = {k: np.array(v, dtype=float) for k, v in rec.items()}
    for key, width in (("td_err", 2), ("ballistic_err", 2), ("foot_err", 2), ("impulse_dv", 3),
                       ("impulse_dv_qp", 3), ("impulse_dv_qp_early", 3), ("flight_dv", 3)):
        out[key] = out[key].reshape(-1, width)
    for key in ("leg", "start", "stop"):
        out[key] = out[key].astype(int)
    out["complete"] = out["complete"].astype(bool)
    return out


_FALL_TIME = re.compile(r"t = ([0-9.]+) s")


def fall_time(summary: dict) -> float | None:
    if summary.get("status") == "ok":
        return None
    match = _FALL_TIME.search(summary.get("reason", ""))
    return float(match.group(1)) if match else float(summary.get("duration", float("nan")))


def _max(values) -> float | None:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(values.max()) if len(values) else None


def _mean(values) -> float | None:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(values.mean()) if len(values) else None


def _median(values) -> float | None:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(np.median(values)) if len(values) else None


def measure(result: RunResult, params, torque_limits: np.ndarray | None = None) -> dict:
    """The table's numbers of one run (module docstring of :func:`stance_records`); None where
    a quantity does not apply (no torso, no joints)."""
    log, summary = result.log, result.summary
    t = log["t"]
    rec = stance_records(log, params, params.mass)
    keep = slice(SKIP, None)
    td = np.linalg.norm(rec["td_err"][keep], axis=1)
    ballistic = np.linalg.norm(rec["ballistic_err"][keep], axis=1)
    foot = np.linalg.norm(rec["foot_err"][keep], axis=1)
    complete = rec["complete"][keep]
    late = t >= t[-1] - 5.0 if len(t) else np.zeros(0, bool)
    speed = np.linalg.norm(log["com_vel"][:, :2], axis=1)
    stances = phase_intervals(log["phase"], 1)
    out = {
        "status": summary["status"],
        "reason": summary["reason"],
        "fall_time_s": fall_time(summary),
        "duration_s": float(summary["duration"]),
        "steps": len(stances),
        "alternate": bool(all(int(log["stance_leg"][p.start]) != int(log["stance_leg"][q.start])
                              for p, q in zip(stances, stances[1:]))),
        "speed_last5_mps": float(speed[late].mean()) if late.any() else None,
        "td_error_mean_m": _mean(td),
        "td_error_max_m": _max(td),
        "td_ballistic_error_mean_m": _mean(ballistic),
        "td_ballistic_error_median_m": _median(ballistic),
        "td_ballistic_error_max_m": _max(ballistic),
        "td_height_mean_m": _mean(rec["td_height"][keep]),
        "td_early_mean_s": _mean(rec["td_early"][keep]),
        "foot_error_max_m": _max(foot),
        "foot_error_mean_m": _mean(foot),
        "slip_max_m": _max(rec["slip"][keep]),
        "force_tracking_measured": _median(rec["force_meas"][keep][complete]),
        "force_tracking_measured_max": _max(rec["force_meas"][keep][complete]),
        "force_tracking_qp": _median(rec["force_qp"][keep][complete]),
        "force_tracking_qp_max": _max(rec["force_qp"][keep][complete]),
        "force_tracking_measured_untrimmed": _median(rec["force_meas_full"][keep][complete]),
        "impulse_dv_mean_abs_mps": (np.abs(rec["impulse_dv"][keep][complete]).mean(axis=0)
                                    if complete.any() else None),
        "impulse_dv_qp_mean_abs_mps": (np.abs(rec["impulse_dv_qp"][keep][complete]).mean(axis=0)
                                       if complete.any() else None),
        "impulse_dv_qp_early_mean_abs_mps": (
            np.abs(rec["impulse_dv_qp_early"][keep][complete]).mean(axis=0)
            if complete.any() else None),
        "flight_dv_mean_abs_mps": (np.abs(rec["flight_dv"][keep][complete]).mean(axis=0)
                                   if complete.any() else None),
        "qp_fallbacks": int(np.count_nonzero(log["qp_status"] == 2)),
        "first_fallback_s": (float(t[np.argmax(log["qp_status"] == 2)])
                             if np.any(log["qp_status"] == 2) else None),
        "max_leg_force_N": float(summary["max_leg_force"]),
        "tilt_max_deg": None, "heading_error_max_rad": None,
        "heading_stride_mean_max_rad": None, "torque_ratio_max": None,
        "torque_ratio_per_joint": None, "torque_at_limit_fraction": None,
    }
    angles = torso_angles(log)
    if angles is not None:
        tilt, yaw = angles
        after = t >= ANGLES_AFTER
        heading = wrap(yaw - log["joystick_yaw"])
        if after.any():
            out["tilt_max_deg"] = float(np.degrees(tilt[after].max()))
            out["heading_error_max_rad"] = float(np.abs(heading[after]).max())
        starts = [p.start for p in stances if t[p.start] >= ANGLES_AFTER]
        strides = [abs(float(np.mean(heading[a:b]))) for a, b in zip(starts[:-2], starts[2:])]
        out["heading_stride_mean_max_rad"] = max(strides) if strides else None
    if torque_limits is not None and "tau" in log and log["tau"].size:
        ratio = np.abs(log["tau"]) / torque_limits[None, :]
        out["torque_ratio_per_joint"] = ratio.max(axis=0)
        out["torque_ratio_max"] = float(ratio.max())
        out["torque_at_limit_fraction"] = float(np.mean(np.any(ratio >= 0.999, axis=1)))
    return plain(out)


# ----------------------------------------------------------------------------- figures
def _push_span(ax, scenario: Scenario) -> None:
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


def _window(log: dict, t0: float, n: int = 3) -> tuple[int, int] | None:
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
    """Three stances: f_leg_des against the applied force (point mass) and against the QP's
    planned and MuJoCo's measured total ground force (biped)."""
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
    fig.suptitle(f"{spec.title}: leg force of three stances", fontsize=10)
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


# ----------------------------------------------------------------------------- page
ROWS = (
    ("status", "status", None),
    ("steps", "stances", None),
    ("speed_last5_mps", "mean speed, last 5 s [m/s]", 1.0),
    ("td_error_mean_m", "touch-down error at the first stance tick, mean [mm]", 1e3),
    ("td_error_max_m", "touch-down error at the first stance tick, max [mm]", 1e3),
    ("td_ballistic_error_median_m", "touch-down error at the z_TD crossing (ballistic), median [mm]", 1e3),
    ("td_ballistic_error_max_m", "touch-down error at the z_TD crossing (ballistic), max [mm]", 1e3),
    ("td_height_mean_m", "CoM height at the first stance tick - z_TD, mean [mm]", 1e3),
    ("foot_error_max_m", "stance foot - its target, max [mm]", 1e3),
    ("slip_max_m", "slip per stance, max [mm]", 1e3),
    ("tilt_max_deg", "torso tilt, max [deg]", 1.0),
    ("heading_error_max_rad", "heading error, max [rad]", 1.0),
    ("heading_stride_mean_max_rad", "heading error, stride mean, max [rad]", 1.0),
    ("force_tracking_qp", "force tracking, QP plan vs f_leg_des (median stance) [%]", 100.0),
    ("force_tracking_measured", "force tracking, applied vs f_leg_des (median stance) [%]", 100.0),
    ("force_tracking_measured_max", "force tracking, applied vs f_leg_des (worst stance) [%]", 100.0),
    ("torque_ratio_max", "max \\|tau\\| / limit [%]", 100.0),
    ("qp_fallbacks", "QP fallbacks [ticks]", None),
)


def _cell(run: dict, key: str, scale: float | None) -> str:
    value = run.get(key)
    if key == "status":
        return "ok" if value == "ok" else f"**fell at {fmt(run.get('fall_time_s'))} s**"
    if value is None:
        return "-"
    if scale is None:
        return str(value)
    value = value * scale
    if key == "td_height_mean_m" or abs(value) >= 0.1 or value == 0:
        return fmt(value)
    return f"{value:.2g}"


def table(entry: dict) -> list[str]:
    runs = entry["runs"]
    lines = ["| quantity | " + " | ".join(label for _, label in RUNS) + " |",
             "|---|" + "---|" * len(RUNS)]
    for key, label, scale in ROWS:
        lines.append(f"| {label} | " + " | ".join(_cell(runs[k], key, scale) for k, _ in RUNS)
                     + " |")
    return lines


def _mm(value) -> str:
    return "-" if value is None else f"{value * 1e3:.1f} mm"


def _um(value) -> str:
    if value is None:
        return "-"
    return f"{value:.1e} m" if abs(value) < 1e-8 else f"{value * 1e6:.2g} um"


def observations(entry: dict, spec_key: str) -> list[str]:
    """Sentences on where the point mass and the biped differ, from the numbers."""
    runs = entry["runs"]
    pm, pb, pd, bp = (runs[k] for k, _ in RUNS)
    pushed = spec_key.startswith("push")
    lines = []
    if pd["td_ballistic_error_median_m"] is not None:
        lines.append(
            "- **The template is dead-beat on its own plant.** With its leg force applied "
            "unprojected, the point mass crosses z_TD at the planned touch-down point to "
            f"{_um(pd['td_ballistic_error_median_m'])} (median; round-off)"
            + (f", except after the push, which acts in flight where no leg can correct it "
               f"({_mm(pd['td_ballistic_error_max_m'])} at most)" if pushed else "")
            + ". Through the whole-body QP the point foot can only push along the leg (the QP "
            "equals the projection (29)), so the applied force differs from f_leg_des by "
            f"{fmt((pb['force_tracking_measured'] or 0) * 100)} % and the crossing misses by "
            f"{_mm(pb['td_ballistic_error_median_m'])} (biped's template; paper's: "
            f"{_mm(pm['td_ballistic_error_median_m'])}), the same every step: the next stance "
            "starts from the measured state. At the first stance tick the CoM is up to one tick "
            "past the crossing, so that figure also holds the tick's sampling (< speed x 1 ms).")
    if bp["td_error_mean_m"] is not None:
        early = bp.get("td_early_mean_s")
        lines.append(
            f"- **The biped's touch-down errors** are {_mm(bp['td_error_mean_m'])} on average "
            f"({_mm(bp['td_error_max_m'])} at most) at the first stance tick. Two parts: the "
            "ballistic flight itself aims "
            f"{_mm(bp['td_ballistic_error_median_m'])} (median) off the target, because the "
            "take-off state of the stance before was off (next item); and the foot meets the "
            f"floor early, with the CoM {fmt((bp['td_height_mean_m'] or 0) * 1e3)} mm above z_TD "
            + (f"({fmt(early * 1e3)} ms before it would cross z_TD), " if early is not None else "")
            + "so the stance starts before the CoM reaches the planned point"
            + (" (here the two partly cancel)" if (bp["td_ballistic_error_median_m"] or 0)
               > bp["td_error_mean_m"] else "") + ". The template "
            "plans each stance from the measured touch-down state, so the errors do not add up; "
            f"the stance foot lands within {_mm(bp['foot_error_max_m'])} of its target and "
            f"slips at most {_mm(bp['slip_max_m'])}.")
    dv, dvq, fdv = (bp.get(k) for k in ("impulse_dv_mean_abs_mps", "impulse_dv_qp_mean_abs_mps",
                                       "flight_dv_mean_abs_mps"))
    if dv is not None:
        lines.append(
            f"- **Force.** The QP's planned CoM force follows f_leg_des to "
            f"{fmt(bp['force_tracking_qp'] * 100)} % (RMS / peak, median stance), the force "
            f"MuJoCo measures to {fmt(bp['force_tracking_measured'] * 100)} % (worst stance "
            f"{fmt(bp['force_tracking_measured_max'] * 100)} %). The QP gives up some CoM force "
            f"against its other tasks (the angular-momentum task that holds the torso weighs "
            f"{entry.get('w_angular', '?')}, the CoM momentum task {entry.get('w_momentum', '?')}) "
            "and its limits (centre of pressure within the sole, friction pyramid, the contact "
            "ramp); the gap between plan and measurement is the plant's (MuJoCo's soft contacts "
            "on its own model of the URDF). Integrated over a stance, "
            f"applied minus desired changes the CoM velocity by ({dv[0]:.3f}, {dv[1]:.3f}, "
            f"{dv[2]:.3f}) m/s (mean |x|, |y|, |z|; the QP plan alone: ({dvq[0]:.3f}, "
            f"{dvq[1]:.3f}, {dvq[2]:.3f}) m/s), and the foot still touching the floor after the "
            f"planned lift-off adds ({fdv[0]:.3f}, {fdv[1]:.3f}, {fdv[2]:.3f}) m/s: over a "
            "0.29 s flight a few centimetres per second make the centimetres of the ballistic "
            "part above.")
        dve = bp.get("impulse_dv_qp_early_mean_abs_mps")
        if dve is not None and dvq[1] > 0 and dv[2] > 0:
            lines.append(
                f"  Lateral: the plan's own error is {dvq[1] / max(dv[1], 1e-12) * 100:.0f} % of "
                f"the measured one, and its first {EARLY * 1e3:.0f} ms alone carry "
                f"{dve[1]:.3f} m/s (the planned F_y jumps at touch-down while f_leg_des starts "
                "from 0, see the forces figure). Vertical: the plan is close "
                f"({dvq[2]:.3f} m/s) and {max(1 - dvq[2] / dv[2], 0) * 100:.0f} % of the "
                "measured error comes from the plant.")
    if bp["tilt_max_deg"] is not None:
        lines.append(
            f"- **Torso.** Tilt up to {fmt(bp['tilt_max_deg'])} deg; the heading error reaches "
            f"{fmt(bp['heading_error_max_rad'])} rad while its mean over a stride stays within "
            f"{fmt(bp['heading_stride_mean_max_rad'])} rad. The yaw swings with the legs: the "
            "legs' fore-aft swing (one leg forward, the other back) carries yaw angular momentum "
            "about the hips, which turns the torso the other way in flight, where no ground "
            "torque can act, and back in the next stance. " + entry.get("yaw_note", "")
            + " The point mass has no torso (\"-\").")
    if bp["torque_ratio_max"] is not None:
        lines.append(
            f"- **Torques.** Largest \\|tau\\| / limit {fmt(bp['torque_ratio_max'] * 100)} %; "
            f"{fmt(bp['torque_at_limit_fraction'] * 100)} % of the ticks have a joint at its "
            "limit (red bars: those joints).")
    if bp["status"] != "ok":
        lines.append(f"- **Fall.** biped3d fell: {bp['reason']}. {entry.get('fall_note', '')}")
    if bp["qp_fallbacks"]:
        lines.append(f"- **QP fallbacks.** {bp['qp_fallbacks']} ticks of biped3d used the "
                     f"fallback (first at {fmt(bp['first_fallback_s'])} s).")
    return lines


def _weights(controller: ControllerConfig) -> dict:
    from ..wbc.settings import WbcSettings

    try:
        w = WbcSettings.from_table(controller.wbc)
    except Exception:  # noqa: BLE001 - a sentence, not a check
        return {}
    stance = dict(w.stance)
    return {"w_angular": f"{stance.get('w_angular_momentum', w.w_angular_momentum):g}",
            "w_momentum": f"{stance.get('w_momentum', w.w_momentum):g}"}


def yaw_note(controller: ControllerConfig) -> str:
    """How the controller's [wbc] table treats the yaw (from its values, not hard-coded)."""
    from ..wbc.settings import WbcSettings

    try:
        w = WbcSettings.from_table(controller.wbc)
    except Exception:  # noqa: BLE001 - a sentence, not a check
        return ""
    parts = [f"`controllers/{controller.name}.toml` weights the yaw row of the angular-momentum "
             f"task by {w.angular_momentum_yaw_weight:g} and holds the heading with the torso "
             f"task's yaw row (relative weight {w.torso_yaw_weight:g}, gains kp "
             f"{w.torso_yaw_kp:g}, kd {w.torso_yaw_kd:g} against {w.torso_kp:g}, {w.torso_kd:g} "
             "for roll and pitch): a soft spring, since holding the torso stiffly against the "
             "swing made it grow from stride to stride."]
    return " ".join(parts)


def fall_note(result: RunResult, records: dict, params) -> str:
    """What the log shows in the 2 s before a fall."""
    log = result.log
    t = log["t"]
    if not len(t):
        return ""
    end = t[-1]
    near = records["t"] >= end - 2.0
    td = np.linalg.norm(records["td_err"], axis=1)
    parts = []
    if near.any():
        parts.append("touch-down errors of the last stances: "
                     + ", ".join(f"{v * 100:.1f}" for v in td[near]) + " cm")
        foot = np.linalg.norm(records["foot_err"], axis=1)
        parts.append("stance foot off its target by " + ", ".join(f"{v * 100:.1f}" for v in foot[near])
                     + " cm")
    angles = torso_angles(log)
    if angles is not None:
        tilt, yaw = angles
        heading = wrap(yaw - log["joystick_yaw"])
        for limit in (15.0, 30.0):
            above = np.flatnonzero(np.degrees(tilt) > limit)
            if len(above):
                parts.append(f"tilt above {limit:g} deg from {t[above[0]]:.2f} s")
        parts.append(f"heading error {np.abs(heading[t >= end - 2.0]).max():.2f} rad at most in "
                     "those 2 s")
    fb = np.flatnonzero(log["qp_status"] == 2)
    if len(fb):
        parts.append(f"QP fallbacks from {t[fb[0]]:.2f} s ({len(fb)} ticks)")
    z = log["com_pos"][:, 2]
    low = np.flatnonzero(z < params.z_floor + 0.8 * params.touchdown_height)
    if len(low):
        parts.append(f"CoM below {0.8 * params.touchdown_height:.2f} m from {t[low[0]]:.2f} s")
    return "In the 2 s before: " + "; ".join(parts) + "." if parts else ""


INTRO = """
The BID template plans for a 50 kg point mass with massless point feet. Here the same
scenarios run on that point mass (tracked by the whole-body QP, as in `bid-wbc run`) and on
`biped3d`, the 50 kg URDF biped (heavy torso, two 6-DOF legs with flat feet) simulated in MuJoCo
with the whole-body QP of `controllers/biped3d.toml`. This page is generated; regenerate it with

```bash
bid-wbc reproduce --multibody --out DIR [--docs docs]        # or:
python examples/compare_multibody.py --out DIR [--docs docs] [--quick]
```

Runs, per scenario:

- **point mass (paper)**: `controllers/paper.toml` (sway offset 0.06 m), whole-body QP;
- **point mass, biped's template**: the same point mass and QP settings with the template
  parameters of `controllers/biped3d.toml` (sway offset 0.03 m, swing height 0.12 m), so it
  plans the motion the biped is asked to run: the fair reference;
- **point mass, biped's template, unprojected**: the same with the template's leg force applied
  as it is (tracker `direct`), which shows the template's own dead-beat property without the
  point foot's projection (29);
- **biped3d (MuJoCo)**: `simulate("biped3d", scenario, RunOptions(robot="biped3d"))`.

Definitions (all from the logs, `bid_wbc/reproduce/multibody.py`; the first {skip} stances, the
start from rest, are left out of the per-stance numbers):

- *touch-down error*: horizontal distance between the CoM at the first stance tick and the
  `com_td_target` logged on the tick before (the target the last stance planned); *at the z_TD
  crossing*: the same for the point where the CoM crosses z_TD on a force-free flight from the
  state of the tick before touch-down (the paper's touch-down event; for the biped, whose
  stance starts at the sensed foot contact, the point its flight was heading for);
- *foot error*: stance foot (`foot_pos`: the sole centre for the biped) at touch-down against the
  next foot target logged on the tick before; *slip*: largest horizontal travel of the stance
  foot while MuJoCo reports it in contact;
- *force tracking*: RMS(F - f_leg_des) / peak |f_leg_des| over a stance, {trim} ticks left out at
  each end (the contact ramp and the lift-off); F is the QP's planned CoM force (biped: the sum of
  the planned contact forces, `foot_force_qp`) or the force that acted (point mass: `f_leg`;
  biped: MuJoCo's measured ground force on both feet, `foot_force`);
- *tilt*: angle of the torso's z axis from vertical; *heading error*: torso yaw minus the
  joystick's heading, both after {after:g} s; *stride mean*: its mean from a touch-down to the next
  touch-down of the same leg;
- *mean speed*: horizontal CoM speed averaged over the last 5 s of the run (of a fallen run:
  the 5 s before the fall).
"""


def markdown(results: dict, image_prefix: str = "") -> str:
    meta = results["meta"]
    mode = ("**quick run** (3 s runs, few figures: not the documented numbers)"
            if meta["quick"] else "full run")
    lines = ["# The template on a point mass and on a multibody biped", ""]
    lines += [INTRO.strip().replace("{skip}", str(SKIP)).replace("{trim}", str(TRIM))
              .replace("{after:g}", f"{ANGLES_AFTER:g}"), ""]
    lines += [f"Generated ({mode}) on {meta['date']} in {meta['wall_time_s']:.0f} s on "
              f"{meta['machine']}.", ""]
    lines += ["## Summary", "", "| scenario | " + " | ".join(l for _, l in RUNS) + " |",
              "|---|" + "---|" * len(RUNS)]
    for spec in SCENARIOS:
        entry = results["scenarios"].get(spec.key)
        if entry is None:
            continue
        cells = []
        for key, _ in RUNS:
            run = entry["runs"][key]
            text = _cell(run, "status", None)
            if run["td_error_mean_m"] is not None:
                text += f", touch-down {_cell(run, 'td_error_mean_m', 1e3)} mm mean"
            cells.append(text)
        lines.append(f"| {spec.title} | " + " | ".join(cells) + " |")
    lines.append("")
    for spec in SCENARIOS:
        entry = results["scenarios"].get(spec.key)
        if entry is None:
            continue
        lines += [f"## {spec.title}", "", f"Scenario: {entry['description']}.", ""]
        lines += table(entry) + [""]
        lines += observations(entry, spec.key) + [""]
        for name in entry["figures"]:
            lines += [f"![{name}]({image_prefix}{name})", ""]
    lines += ["## Figures", "",
              "Per scenario: `*_paths.png` CoM paths from above with the feet at touch-down "
              "(circles: point mass, crosses: biped) and the CoM height; `*_steps.png` per "
              "touch-down the CoM's and the stance foot's error and the force tracking of each "
              "stance (log scales: the point mass's errors are micrometres and 1e-8); "
              "`*_forces.png` three stances of f_leg_des against the applied force (point mass "
              "with the biped's template; biped: QP-planned and MuJoCo-measured, both feet "
              "summed); `*_biped.png` the biped's joint torques against their limits, the ground "
              "force per foot, the torso's tilt and heading error. The orange band is the push.",
              "", "## JSON", "",
              "`multibody.json`: `meta` (mode, date, machine, wall time, the runs' controllers), "
              "`scenarios.<key>.runs.<run>` with the numbers of the tables (SI units: m, rad, "
              "deg for the tilt, ratios for the force tracking and torques) and more "
              "(`torque_ratio_per_joint` in `meta.actuated_joints` order, impulse errors, first "
              "fallback), and `scenarios.<key>.stances.<run>`: the per-stance records behind the "
              "figures.", ""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- entry point
def compare_multibody(out_dir: str | Path, docs_dir: str | Path | None = None,
                      quick: bool = False, progress: bool = True) -> dict:
    """Run every scenario on the four runs, write figures, ``multibody.md`` and
    ``multibody.json`` into ``out_dir`` (and the page into ``docs_dir``); return the JSON dict.

    ``quick``: 3 s runs (the push at 2 s) and only the first scenario's paths and steps figures
    (for tests; not the documented numbers).
    """
    from ..robot import load_robot

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    ctrls = controllers()
    robot = load_robot("biped3d")
    limits = np.asarray(robot.torque_limits, dtype=float)
    bar = Progress(len(SCENARIOS) * (len(RUNS) + 1), enabled=progress)
    results: dict = {"scenarios": {}}
    figures: list[str] = []
    for i, spec in enumerate(SCENARIOS):
        scenario = spec.build(quick)
        runs, metrics, records = {}, {}, {}
        for key, label in RUNS:
            runs[key] = step(bar, f"{spec.key}: {label}",
                             lambda key=key: run_one(key, ctrls[key], scenario))
            params = ctrls[key].template
            metrics[key] = measure(runs[key], params, limits if key == "biped3d" else None)
            records[key] = stance_records(runs[key].log, params, params.mass)
        entry = {"title": spec.title, "description": spec.description,
                 "duration_s": scenario.duration, "runs": metrics,
                 "stances": {k: plain({n: v for n, v in r.items()
                                       if n not in ("start", "stop")}) for k, r in records.items()},
                 "figures": []}
        entry["yaw_note"] = yaw_note(ctrls["biped3d"])
        entry.update(_weights(ctrls["biped3d"]))
        if runs["biped3d"].summary["status"] != "ok":
            entry["fall_note"] = fall_note(runs["biped3d"], records["biped3d"],
                                           ctrls["biped3d"].template)
        t0 = spec.focus(quick)

        def draw():
            paths = [plot_paths(spec, scenario, runs, out),
                     plot_steps(spec, scenario, runs, records, out)]
            if not quick:
                paths += [plot_forces(spec, scenario, runs, t0, out),
                          plot_biped(spec, scenario, runs["biped3d"], metrics["biped3d"],
                                     robot.actuated_joints, t0, out)]
            return paths

        if not quick or i == 0:
            paths = step(bar, f"{spec.key}: figures", draw)
            entry["figures"] = [p.name for p in paths]
            figures += entry["figures"]
        else:
            bar.count += 1
        results["scenarios"][spec.key] = entry
    results["meta"] = {
        "quick": quick, "date": datetime.date.today().isoformat(),
        "wall_time_s": time.perf_counter() - started,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}, "
                   f"Python {platform.python_version()}",
        "runs": {key: {"label": label, "controller": ctrls[key].name,
                       "robot": "biped3d" if key == "biped3d" else "point_mass_biped",
                       "template": {k: v for k, v in vars(ctrls[key].template).items()
                                    if k != "source"}}
                 for key, label in RUNS},
        "actuated_joints": list(robot.actuated_joints),
        "torque_limits_Nm": limits,
        "skip_stances": SKIP, "trim_ticks": TRIM, "angles_after_s": ANGLES_AFTER,
        "figures": figures,
        "required_run_keys": list(REQUIRED_RUN_KEYS),
    }
    results = plain(results)
    write_json(results, out / "multibody.json")
    (out / "multibody.md").write_text(markdown(results))
    if docs_dir is not None:
        docs = Path(docs_dir)
        images = docs / "img" / "multibody"
        images.mkdir(parents=True, exist_ok=True)
        for name in figures:
            shutil.copyfile(out / name, images / name)
        (docs / "multibody.md").write_text(markdown(results, image_prefix="img/multibody/"))
    return results
