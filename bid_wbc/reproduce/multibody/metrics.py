"""Measurements of the multibody comparison, all from a run's log and summary, never from the
planner's own predictions: per-stance records (:func:`stance_records`), the numbers of a run's
table (:func:`measure`), the torso's angles (:func:`torso_angles`) and what the log shows before
a fall (:func:`fall_signs`).
"""
from __future__ import annotations

import math

import numpy as np

from ...analysis import phase_intervals
from ...run import RunResult
from ..common import plain

__all__ = ["SKIP", "TRIM", "EARLY", "ANGLES_AFTER", "SPEED_WINDOW", "FALL_WINDOW",
           "TILT_MARKS", "LOW_COM_FRACTION", "REQUIRED_RUN_KEYS", "torso_angles", "wrap",
           "stance_records", "measure", "fall_signs"]

SKIP = 2
"""First stances left out of the touch-down, slip and force figures (the start from rest)."""
TRIM = 5
"""Ticks left out at each end of a stance for the force-tracking figure (contact ramp, lift-off)."""
EARLY = 0.03
"""The first part of a stance [s] whose planned-force impulse is reported apart."""
ANGLES_AFTER = 2.0
"""Tilt and heading are measured after this time [s] (the acceleration from rest)."""
SPEED_WINDOW = 5.0
"""The mean speed is taken over the last this many seconds of a run [s]."""
FALL_WINDOW = 2.0
""":func:`fall_signs` looks at the last this many seconds before a fall [s]."""
TILT_MARKS = (15.0, 30.0)
"""Tilts [deg] whose first crossing before a fall :func:`fall_signs` reports."""
LOW_COM_FRACTION = 0.8
"""A CoM below z_floor + this fraction of the touch-down height counts as sunk (before a fall)."""

REQUIRED_RUN_KEYS = (
    "status", "fall_time_s", "steps", "speed_last5_mps", "td_error_mean_m", "td_error_max_m",
    "foot_error_max_m", "slip_max_m", "tilt_max_deg", "heading_error_max_rad",
    "heading_stride_mean_max_rad", "force_tracking_measured", "force_tracking_qp",
    "qp_fallbacks", "torque_ratio_max",
)
"""Keys every run of ``multibody.json`` holds (None where a quantity does not apply)."""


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
    """Angles [rad] wrapped into (-pi, pi]."""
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
    QP-planned force, ``impulse_dv_qp_early`` over its first ``EARLY`` s; ``flight_dv`` (n, 3):
    the ground impulse in the flight after the stance (a foot still touching after the planned
    lift-off) / mass [m/s]; ``td_early``: time the CoM would still have fallen ballistically
    from its touch-down state to z_TD [s] (< 0: late).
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


def _finite(values) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    return values[np.isfinite(values)]


def _max(values) -> float | None:
    values = _finite(values)
    return float(values.max()) if len(values) else None


def _mean(values) -> float | None:
    values = _finite(values)
    return float(values.mean()) if len(values) else None


def _median(values) -> float | None:
    values = _finite(values)
    return float(np.median(values)) if len(values) else None


def _flight_times(log: dict, stances: list) -> np.ndarray:
    """Durations [s] of the flights from a stance to the next, the first ``SKIP`` stances'
    flights left out."""
    t = log["t"]
    dt = float(t[1] - t[0]) if len(t) > 1 else 1e-3
    return np.array([(b.start - a.stop) * dt for a, b in zip(stances[SKIP:], stances[SKIP + 1:])],
                    dtype=float)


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
    late = t >= t[-1] - SPEED_WINDOW if len(t) else np.zeros(0, bool)
    speed = np.linalg.norm(log["com_vel"][:, :2], axis=1)
    stances = phase_intervals(log["phase"], 1)

    def mean_abs(key: str):
        return np.abs(rec[key][keep][complete]).mean(axis=0) if complete.any() else None

    out = {
        "status": summary["status"],
        "reason": summary["reason"],
        "fall_time_s": summary["fall_time"],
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
        "impulse_dv_mean_abs_mps": mean_abs("impulse_dv"),
        "impulse_dv_qp_mean_abs_mps": mean_abs("impulse_dv_qp"),
        "impulse_dv_qp_early_mean_abs_mps": mean_abs("impulse_dv_qp_early"),
        "flight_dv_mean_abs_mps": mean_abs("flight_dv"),
        "flight_time_mean_s": _mean(_flight_times(log, stances)),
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


def fall_signs(result: RunResult, records: dict, params) -> dict | None:
    """What the log shows in the last :data:`FALL_WINDOW` s of a run (for a fall): the
    touch-down and foot errors [m] of the stances in it, the first times [s] the tilt passed
    each of :data:`TILT_MARKS`, the largest heading error [rad] in it, the first QP fallback
    [s] and their count, and the first time [s] the CoM sank below
    :data:`LOW_COM_FRACTION` of the touch-down height (None: the log is empty)."""
    log = result.log
    t = log["t"]
    if not len(t):
        return None
    end = t[-1]
    near = records["t"] >= end - FALL_WINDOW
    signs: dict = {"window_s": FALL_WINDOW, "td_errors_m": None, "foot_errors_m": None,
                   "tilt_crossings_s": {}, "heading_error_max_rad": None,
                   "first_fallback_s": None, "fallbacks": 0,
                   "low_com_height_m": LOW_COM_FRACTION * params.touchdown_height,
                   "low_com_from_s": None}
    if near.any():
        signs["td_errors_m"] = np.linalg.norm(records["td_err"], axis=1)[near].tolist()
        signs["foot_errors_m"] = np.linalg.norm(records["foot_err"], axis=1)[near].tolist()
    angles = torso_angles(log)
    if angles is not None:
        tilt, yaw = angles
        heading = wrap(yaw - log["joystick_yaw"])
        for limit in TILT_MARKS:
            above = np.flatnonzero(np.degrees(tilt) > limit)
            if len(above):
                signs["tilt_crossings_s"][limit] = float(t[above[0]])
        signs["heading_error_max_rad"] = float(np.abs(heading[t >= end - FALL_WINDOW]).max())
    fb = np.flatnonzero(log["qp_status"] == 2)
    if len(fb):
        signs["first_fallback_s"] = float(t[fb[0]])
        signs["fallbacks"] = len(fb)
    low = np.flatnonzero(log["com_pos"][:, 2] < params.z_floor + signs["low_com_height_m"])
    if len(low):
        signs["low_com_from_s"] = float(t[low[0]])
    return signs
