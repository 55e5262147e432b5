"""Swing-foot reference trajectories (paper Sec. III-E): polynomial splines from lift-off to the
current (moving) foot target, landing at the predicted touch-down time.

Horizontally the foot follows a minimum-jerk quintic blend from its lift-off position to the
target; vertically the same blend from the lift-off height plus the quartic 16 h s^2 (1 - s)^2
lifts it by h at mid-swing, with zero vertical velocity at lift-off and touch-down (s is the
normalised swing time).  A foot lifts off the floor, except at the start of a run when a
multibody robot's feet hang above it.

A landing speed V > 0 (a robot's sensed touch-down) adds the term V T s^n (1 - s) to the height
(T the swing time, n = :data:`LANDING_POWER`): zero at lift-off with zero velocity, zero at the
landing with velocity -V.  The paper's spline meets the ground with zero vertical velocity, so
that the last tens of milliseconds of a swing lie within millimetres of the ground and a foot
that tracks a centimetre low touches down that much earlier, with the CoM higher than planned.

A swing over an obstacle (:func:`bid_wbc.template.clearance.swing_shape`) adds a bump e l_p(s)
to the height whose peak lies at s_p, the time the foot is over the obstacle:

    l_p(s) = s^a (1 - s)^b / (s_p^a (1 - s_p)^b),   a = max(2, 2 s_p / (1 - s_p)),
                                                    b = max(2, 2 (1 - s_p) / s_p),

1 at s_p, its largest value, with zero velocity at lift-off and touch-down (a, b >= 2);
s_p = 1/2 gives 16 s^2 (1 - s)^2.  A hurdle near the end of a swing's path is crossed late in
the swing: the symmetric quartic would have to rise several times the hurdle's height at
mid-swing for its flanks to clear the hurdle's faces.

A window [a, e] of s (0 <= a < e <= 1) runs the horizontal blend between s = a and s = e
(:func:`horizontal_time`): with a > 0 the foot rises before it moves (a swing that lifts off
next to a rim it must clear, :func:`bid_wbc.template.clearance.swing_shape`), with e < 1 it
moves before it comes down.
"""
from __future__ import annotations

import numpy as np

from ..floats import floats

LANDING_POWER = 4
"""n of the landing term V T s^n (1 - s): its speed builds up in the last part of the swing."""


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
                 lift_height: float, landing_speed: float = 0.0,
                 window: tuple[float, float] = (0.0, 1.0), bump: float = 0.0,
                 peak: float = 0.5) -> tuple[tuple, tuple | None, tuple | None]:
    """:func:`swing_state` as three tuples of floats (x, y, z), for a caller that writes them
    into its own arrays; the velocity and acceleration are None (zero) when the foot rests.
    ``landing_speed`` V [m/s]: the landing term of the module docstring (0: none);
    ``window`` (a, e): the horizontal blend runs from s = a to s = e (:func:`horizontal_time`;
    (0, 1): the paper's spline); ``bump`` e [m] and ``peak`` s_p: the obstacle's bump
    e l_p(s) (module docstring, :func:`lift_profile`; e = 0: none).  ``lift_pos`` and
    ``target``: (x, y, z) [m] as three Python floats each."""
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
    if bump:
        shape, d_shape, dd_shape = lift_profile(s, peak)
        position = (position[0], position[1], position[2] + bump * shape)
        d_lift += bump * d_shape * rate
        dd_lift += bump * dd_shape * rate * rate
    d_xy, dd_xy = d_blend, dd_blend
    start, end = window
    if start or end != 1.0:
        u, rate_u = horizontal_time(s, window), rate / (end - start)
        v = 1.0 - u
        blend_xy = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
        position = (x0 + dx * blend_xy, y0 + dy * blend_xy, position[2])
        moving = start < s < end
        d_xy = 30.0 * u * u * v * v * rate_u if moving else 0.0
        dd_xy = 60.0 * u * v * (1.0 - 2.0 * u) * rate_u * rate_u if moving else 0.0
    velocity = (dx * d_xy, dy * d_xy, dz * d_blend + d_lift)
    acceleration = (dx * dd_xy, dy * dd_xy, dz * dd_blend + dd_lift)
    if landing_speed:
        z, vz, az = landing_term(s, duration, landing_speed)
        position = (position[0], position[1], position[2] + z)
        velocity = (velocity[0], velocity[1], velocity[2] + vz)
        acceleration = (acceleration[0], acceleration[1], acceleration[2] + az)
    return position, velocity, acceleration


def lift_exponents(peak: float) -> tuple[float, float]:
    """The exponents (a, b) of the bump l_p(s) = s^a (1 - s)^b / (s_p^a (1 - s_p)^b) peaking at
    s_p = ``peak`` in (0, 1) (module docstring)."""
    return max(2.0, 2.0 * peak / (1.0 - peak)), max(2.0, 2.0 * (1.0 - peak) / peak)


def lift_profile(s: float, peak: float) -> tuple[float, float, float]:
    """The bump l_p(s) peaking at s_p = ``peak`` (module docstring) and its first and second
    derivatives in s, at the normalised swing time ``s`` in [0, 1]."""
    a, b = lift_exponents(peak)
    if s <= 0.0 or s >= 1.0:
        return 0.0, 0.0, 0.0
    u = 1.0 - s
    value = (s / peak) ** a * (u / (1.0 - peak)) ** b
    slope = a / s - b / u
    return value, value * slope, value * (slope * slope - a / (s * s) - b / (u * u))


def horizontal_time(s: float, window: tuple[float, float]) -> float:
    """The normalised time u = (s - a) / (e - a), clipped to [0, 1], of a horizontal blend
    that runs over the ``window`` (a, e) of the swing time s."""
    start, end = window
    return min(max((s - start) / (end - start), 0.0), 1.0)


def landing_term(s: float, duration: float, speed: float) -> tuple[float, float, float]:
    """The landing term V T s^n (1 - s) of the module docstring at the normalised swing time
    ``s`` of a swing of ``duration`` T [s] with landing speed ``speed`` V [m/s]: its height [m],
    vertical velocity [m/s] and acceleration [m/s^2]."""
    n = LANDING_POWER
    return (speed * duration * s ** n * (1.0 - s),
            speed * (n * s ** (n - 1) - (n + 1) * s ** n),
            speed * (n * (n - 1) * s ** (n - 2) - (n + 1) * n * s ** (n - 1)) / duration)
