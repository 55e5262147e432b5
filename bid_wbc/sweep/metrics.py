"""What a sweep records of one run, from its log (:mod:`bid_wbc.log`).

* ``td_error_max`` [m]: the worst touch-down error after the perturbation:
  ``|com_pos at a touch-down tick - com_td_target logged on the tick before|`` (3D), over the
  touch-downs at or after ``t_perturb``;
* ``recovery_steps``: how many of those touch-downs missed by ``RECOVERY_TOLERANCE`` or more
  before every later one stayed within it (0: no touch-down missed; empty when the last
  touch-down of the run still missed, or the run fell);
* ``peak_leg_force`` [N]: the largest |f_leg| at or after ``t_perturb``;
* ``mean_speed`` [m/s]: the mean horizontal CoM speed at or after ``t_perturb``;
* ``touchdowns``: the touch-downs of the whole run.
"""
from __future__ import annotations

import math

import numpy as np

RECOVERY_TOLERANCE = 0.01
"""Touch-down error [m] under which a step counts as recovered (1 cm)."""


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


def run_metrics(log: dict, t_perturb: float, fell: bool) -> dict:
    """The metrics of the module docstring, None where undefined (no touch-down after the
    perturbation, an empty log)."""
    t_td, err = touchdown_errors(log)
    after = err[t_td >= t_perturb - 1e-12]
    t = log["t"]
    mask = t >= t_perturb - 1e-12
    force = np.linalg.norm(log["f_leg"][mask], axis=1) if mask.any() else np.zeros(0)
    speed = np.linalg.norm(log["com_vel"][mask, :2], axis=1) if mask.any() else np.zeros(0)
    return {
        "td_error_max": _finite(after.max()) if len(after) else None,
        "recovery_steps": None if fell or not len(after) else recovery_steps(after),
        "peak_leg_force": _finite(force.max()) if len(force) else None,
        "mean_speed": _finite(speed.mean()) if len(speed) else None,
        "touchdowns": int(len(touchdown_ticks(log))),
    }


def _finite(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
