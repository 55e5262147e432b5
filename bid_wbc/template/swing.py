"""Swing-foot reference trajectories (paper Sec. III-E): polynomial splines from lift-off to the
current (moving) foot target, landing at the predicted touch-down time.

Horizontally the foot follows a minimum-jerk quintic blend from its lift-off position to the
target; vertically the same blend from the lift-off height plus the quartic 16 h s^2 (1 - s)^2
lifts it by h at mid-swing, with zero vertical velocity at lift-off and touch-down (s is the
normalised swing time).  A foot lifts off the floor, except at the start of a run when a
multibody robot's feet hang above it.
"""
from __future__ import annotations

import numpy as np

from ..floats import floats


def swing_position(lift_pos: np.ndarray, target: np.ndarray, t_lift: float, t_land: float,
                   t: float, lift_height: float) -> np.ndarray:
    """Swing-foot position (3,) [m] at time ``t`` [s] between lift-off and landing (the
    position of :func:`swing_state`)."""
    return swing_state(lift_pos, target, t_lift, t_land, t, lift_height)[0]


def swing_state(lift_pos: np.ndarray, target: np.ndarray, t_lift: float, t_land: float,
                t: float, lift_height: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Swing-foot position [m], velocity [m/s] and acceleration [m/s^2] at time ``t`` [s]: the
    spline of the module docstring and its analytic time derivatives for the current target
    and landing time (not differences of positions: the target moves at every replan).
    Before lift-off and after landing the foot rests (zero velocity and acceleration)."""
    position, velocity, acceleration = swing_values(floats(lift_pos), floats(target), t_lift,
                                                    t_land, t, lift_height)
    if velocity is None:
        return np.array(position), np.zeros(3), np.zeros(3)
    return np.array(position), np.array(velocity), np.array(acceleration)


def swing_values(lift_pos, target, t_lift: float, t_land: float, t: float,
                 lift_height: float) -> tuple[tuple, tuple | None, tuple | None]:
    """:func:`swing_state` as three tuples of floats (x, y, z), for a caller that writes them
    into its own arrays; the velocity and acceleration are None (zero) when the foot rests.
    ``lift_pos`` and ``target``: (x, y, z) [m] as three Python floats each."""
    duration = t_land - t_lift
    raw = 1.0 if duration <= 0.0 else (t - t_lift) / duration
    s = 0.0 if raw < 0.0 else raw
    s = 1.0 if s > 1.0 else s  # min(max(raw, 0.0), 1.0), without the two calls
    x0, y0, z0 = lift_pos
    x1, y1, z1 = target
    u = 1.0 - s
    blend = s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
    lift = 16.0 * lift_height * s * s * u * u
    dx, dy, dz = x1 - x0, y1 - y0, z1 - z0
    position = (x0 + dx * blend, y0 + dy * blend, z0 + dz * blend + lift)
    if not 0.0 < raw < 1.0:
        return position, None, None
    rate = 1.0 / duration
    w = 1.0 - 2.0 * s
    d_blend = 30.0 * s * s * u * u * rate
    dd_blend = 60.0 * s * u * w * rate * rate
    d_lift = 32.0 * lift_height * s * u * w * rate
    dd_lift = 32.0 * lift_height * (1.0 - 6.0 * s + 6.0 * s * s) * rate * rate
    return (position, (dx * d_blend, dy * d_blend, dz * d_blend + d_lift),
            (dx * dd_blend, dy * dd_blend, dz * dd_blend + dd_lift))
