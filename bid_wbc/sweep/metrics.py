"""What a sweep records of one run, from its log (:mod:`bid_wbc.log`).

* ``td_error_max`` [m]: the worst touch-down error after the perturbation:
  ``|com_pos at a touch-down tick - com_td_target logged on the tick before|`` (3D), over the
  touch-downs at or after ``t_perturb``;
* ``recovery_steps``: how many of those touch-downs missed by ``RECOVERY_TOLERANCE`` or more
  before every later one stayed within it (0: no touch-down missed; empty when the last
  touch-down of the run still missed, or the run fell);
* ``speed_recovery_steps``: the same count for the gait's speed, the same measure for every
  controller: over each two-stride window after ``t_perturb`` (touch-down k to k + 2, one leg
  to the same leg, so the sway cancels) the CoM's mean horizontal velocity against the
  joystick's (the heading-frame command turned by the joystick's yaw, averaged over the
  window); a window off by ``SPEED_TOLERANCE`` or more counts as a step not recovered;
* ``peak_leg_force`` [N]: the largest |f_leg| at or after ``t_perturb``;
* ``mean_speed`` [m/s]: the mean horizontal CoM speed at or after ``t_perturb``;
* ``touchdowns``: the touch-downs of the whole run.
"""
from __future__ import annotations

import math

import numpy as np

RECOVERY_TOLERANCE = 0.01
"""Touch-down error [m] under which a step counts as recovered (1 cm)."""
SPEED_TOLERANCE = 0.1
"""Two-stride mean velocity error [m/s] under which a step counts as recovered in speed."""


def touchdown_ticks(log: dict) -> np.ndarray:
    """Indices of the ticks where a stance starts (a stance leg, zero time in stance)."""
    return np.flatnonzero((log["stance_leg"] >= 0) & (log["t_stance"] == 0.0))


def touchdown_errors(log: dict) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and errors [m] of every touch-down with a target on the tick before."""
    ticks = touchdown_ticks(log)
    ticks = ticks[ticks >= 1]
    if not len(ticks):
        return np.zeros(0), np.zeros(0)
    target = log["com_td_target"][ticks - 1]
    error = np.linalg.norm(log["com_pos"][ticks] - target, axis=1)
    keep = np.isfinite(error)
    return log["t"][ticks][keep], error[keep]


def recovery_steps(errors: np.ndarray, tolerance: float = RECOVERY_TOLERANCE) -> int | None:
    """Touch-downs off by ``tolerance`` or more before all later ones are within it; None
    when the last one is still off (not recovered)."""
    off = np.flatnonzero(errors >= tolerance)
    if not len(off):
        return 0
    if off[-1] == len(errors) - 1:
        return None
    return int(off[-1]) + 1


def stride_speed_errors(log: dict, t_perturb: float) -> np.ndarray:
    """|mean CoM velocity - mean joystick velocity| [m/s] over each two-stride window that
    starts at a touch-down at or after ``t_perturb`` (module docstring)."""
    ticks = touchdown_ticks(log)
    ticks = ticks[log["t"][ticks] >= t_perturb - 1e-12]
    t, pos = log["t"], log["com_pos"]
    yaw, cmd = log["joystick_yaw"], log["cmd_vel"]
    errors = []
    for a, b in zip(ticks[:-2], ticks[2:]):
        mean_vel = (pos[b, :2] - pos[a, :2]) / (t[b] - t[a])
        c, s = np.cos(yaw[a:b]), np.sin(yaw[a:b])
        command = np.array(((c * cmd[a:b, 0] - s * cmd[a:b, 1]).mean(),
                            (s * cmd[a:b, 0] + c * cmd[a:b, 1]).mean()))
        errors.append(float(np.linalg.norm(mean_vel - command)))
    return np.array(errors)


def run_metrics(log: dict, t_perturb: float, fell: bool) -> dict:
    """The metrics of the module docstring, None where undefined (no touch-down after the
    perturbation, an empty log)."""
    t_td, err = touchdown_errors(log)
    after = err[t_td >= t_perturb - 1e-12]
    t = log["t"]
    mask = t >= t_perturb - 1e-12
    force = np.linalg.norm(log["f_leg"][mask], axis=1) if mask.any() else np.zeros(0)
    speed = np.linalg.norm(log["com_vel"][mask, :2], axis=1) if mask.any() else np.zeros(0)
    speed_err = stride_speed_errors(log, t_perturb) if len(t) else np.zeros(0)
    return {
        "td_error_max": _finite(after.max()) if len(after) else None,
        "recovery_steps": None if fell or not len(after) else recovery_steps(after),
        "speed_recovery_steps": None if fell or not len(speed_err)
        else recovery_steps(speed_err, SPEED_TOLERANCE),
        "peak_leg_force": _finite(force.max()) if len(force) else None,
        "mean_speed": _finite(speed.mean()) if len(speed) else None,
        "touchdowns": int(len(touchdown_ticks(log))),
    }


def _finite(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
