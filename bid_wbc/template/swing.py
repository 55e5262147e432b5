"""Swing-foot reference trajectories (paper Sec. III-E): polynomial splines from lift-off to the
current (moving) foot target, landing at the predicted touch-down time.

Horizontally the foot follows a minimum-jerk quintic blend from its lift-off position to the
target; vertically the quartic z_floor + 16 h s^2 (1 - s)^2 lifts it by h at mid-swing, with zero
vertical velocity at lift-off and touch-down (s is the normalised swing time).
"""
from __future__ import annotations

import numpy as np


def swing_position(lift_pos: np.ndarray, target: np.ndarray, t_lift: float, t_land: float,
                   t: float, lift_height: float, z_floor: float) -> np.ndarray:
    """Swing-foot position (3,) [m] at time ``t`` [s] between lift-off and landing."""
    duration = t_land - t_lift
    s = 1.0 if duration <= 0.0 else min(max((t - t_lift) / duration, 0.0), 1.0)
    blend = s * s * s * (10.0 + s * (-15.0 + 6.0 * s))  # minimum-jerk quintic
    x0, y0 = float(lift_pos[0]), float(lift_pos[1])
    x1, y1, z1 = float(target[0]), float(target[1]), float(target[2])
    lift = 16.0 * lift_height * s * s * (1.0 - s) ** 2
    return np.array((x0 + (x1 - x0) * blend, y0 + (y1 - y0) * blend,
                     z_floor + (z1 - z_floor) * blend + lift))
