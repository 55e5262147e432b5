"""Swing-foot lift over terrain: from the ground along the swing path, not a fixed height.

The swing spline (:mod:`bid_wbc.template.swing`) puts the foot at

    z(s) = z_0 + (z_1 - z_0) b(s) + h l(s),   b = s^3 (10 - 15 s + 6 s^2),  l = 16 s^2 (1 - s)^2

at the normalised swing time s, over the straight line from the lift-off (x_0, y_0) to the
target (x_1, y_1) (the same blend b).  On the flat floor the lift h is ``swing_height``.  On
terrain the sole (a disc of the sole's radius around the foot frame, :mod:`.sole`) must clear
the ground G(s) under it by ``swing_height`` l(s) (the flat floor's clearance, vanishing at
lift-off and touch-down, where the foot stands on its ground):

    z(s) >= G(s) + swing_height l(s)   <=>   h >= swing_height + (G(s) - z_0 - (z_1 - z_0) b(s)) / l(s)

:func:`swing_lift` takes the least such h over interior samples of s (ground up to
:data:`TOLERANCE` above the blend allowed), and never less than ``swing_height``.  A step up between the two footholds raises h only by what the straight
blend does not already climb; on flat ground h is ``swing_height``.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .swing import lift_exponents, lift_profile

SAMPLES = 24
"""Interior samples of the normalised swing time s."""
TOLERANCE = 0.01
"""Ground up to this above the blend is no obstacle [m]: a lift-off measured a few millimetres
under its ground (a MuJoCo foot sinks in) would otherwise ask for a lift of metres at the
samples near s = 0, where l(s) is small."""
_RING = 8
"""Points on the sole's rim at each sample (besides its centre)."""

_S = (np.arange(SAMPLES) + 0.5) / SAMPLES


def _min_jerk(u: np.ndarray) -> np.ndarray:
    """The blend b(u) = u^3 (10 - 15 u + 6 u^2) of the swing (module docstring)."""
    return u ** 3 * (10.0 + u * (-15.0 + 6.0 * u))


_BLEND = _min_jerk(_S)
_LIFT = 16.0 * _S ** 2 * (1.0 - _S) ** 2
_ANGLES = np.linspace(0.0, 2.0 * np.pi, _RING, endpoint=False)
_DISC = np.vstack((np.zeros((1, 2)), np.column_stack((np.cos(_ANGLES), np.sin(_ANGLES)))))


PAPER_WINDOW = (0.0, 1.0)
"""The swing's horizontal blend over the whole swing (the paper's spline)."""
OBSTACLE_CLEARANCE = 0.03
"""A sole passing over an obstacle keeps this much more above its top where it crosses its
faces [m], besides the flat floor's clearance (the swing foot tracks its spline to a centimetre
or two, and the foot's box is deeper than its contact points)."""
PEAK_RANGE = (0.25, 0.75)
"""The obstacle bump's peak s_p is kept within this range of s: a peak nearer an end would
climb or drop its whole height in a sliver of the swing."""


class SwingShape(NamedTuple):
    """How a swing spline (:func:`~bid_wbc.template.swing.swing_values`) rises: the lift h [m]
    of its quartic, the window of s of its horizontal blend, and the bump e [m] peaking at
    s_p (``peak``) of a swing over an obstacle."""

    lift: float
    window: tuple[float, float] = PAPER_WINDOW
    bump: float = 0.0
    peak: float = 0.5


def _bump_samples(peak: float) -> np.ndarray:
    """The bump l_p(s) peaking at ``peak`` at the samples of s."""
    a, b = lift_exponents(peak)
    return (_S / peak) ** a * ((1.0 - _S) / (1.0 - peak)) ** b


def _horizontal_blend(window: tuple[float, float]) -> np.ndarray:
    """The horizontal blend b(u) at the samples of s, run over the ``window`` (a, e) of s."""
    start, end = window
    if not start and end == 1.0:
        return _BLEND
    return _min_jerk(np.clip((_S - start) / (end - start), 0.0, 1.0))


def ground_under_path(terrain, lift_pos: np.ndarray, target: np.ndarray,
                      radius: float, window: tuple[float, float] = (0.0, 1.0)) -> np.ndarray:
    """G(s) [m]: the highest ground under the sole (centre and ``radius`` [m] rim) at each
    sample of s, the foot frame on the blend from ``lift_pos`` to ``target`` (x, y) [m], run over
    the ``window`` of s (:func:`~bid_wbc.template.swing.horizontal_time`)."""
    blend = _horizontal_blend(window)
    x = lift_pos[0] + (target[0] - lift_pos[0]) * blend
    y = lift_pos[1] + (target[1] - lift_pos[1]) * blend
    px = x[:, None] + radius * _DISC[None, :, 0]
    py = y[:, None] + radius * _DISC[None, :, 1]
    return terrain.heights(px, py).max(axis=1)


def swing_lift(terrain, lift_pos: np.ndarray, target: np.ndarray, swing_height: float,
               radius: float, window: tuple[float, float] = (0.0, 1.0)) -> float:
    """The lift h [m] of the swing spline from ``lift_pos`` to ``target`` (3,) [m] that keeps
    the sole (``radius`` [m]) ``swing_height`` l(s) above the ground (module docstring), its
    horizontal blend run over the ``window`` of s."""
    ground = ground_under_path(terrain, lift_pos, target, radius, window)
    base = lift_pos[2] + (target[2] - lift_pos[2]) * _BLEND
    need = float(np.max((ground - base - TOLERANCE) / _LIFT))
    return swing_height + max(need, 0.0)


WINDOWS = (PAPER_WINDOW, (0.15, 1.0), (0.3, 1.0))
"""The windows of s over which :func:`swing_shape` may run the horizontal blend: the foot may
rise first.  Windows ending before s = 1 (the foot moving before it comes down) made
biped3d's stairs fall at 10.2 s and its hurdles at 3.9 s (a heel on the first hurdle)."""
LIFT_GAIN = 0.05
"""Another window is taken when it lowers the lift by more than this [m]."""


def swing_shape(terrain, lift_pos: np.ndarray, target: np.ndarray, swing_height: float,
                radius: float) -> SwingShape:
    """The lift h [m] and the window of s of the horizontal blend of a swing over terrain: of
    :data:`WINDOWS`, the one with the least :func:`swing_lift`, another than the paper's (0, 1)
    only where it lowers the lift by more than :data:`LIFT_GAIN`.  A path that crosses a rim
    next to the lift-off, where l(s) is small, would otherwise fling the foot up by most of a
    metre: the foot rises before it moves.  Where
    the paper's spline needs no more than ``swing_height`` (the flat, most steps) it is kept
    without trying the others."""
    best_h, best = swing_lift(terrain, lift_pos, target, swing_height, radius), WINDOWS[0]
    if best_h <= swing_height + LIFT_GAIN:
        return SwingShape(best_h, best)
    for window in WINDOWS[1:]:
        h = swing_lift(terrain, lift_pos, target, swing_height, radius, window)
        if h < best_h - LIFT_GAIN:
            best_h, best = h, window
    return SwingShape(best_h, best)


def inverse_blend(beta: float) -> float:
    """The normalised swing time s in [0, 1] at which the blend b(s) (module docstring) is
    ``beta`` in [0, 1] (bisection: b increases monotonically)."""
    lo, hi = 0.0, 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if mid ** 3 * (10.0 + mid * (-15.0 + 6.0 * mid)) < beta:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _crossing(patch, lift_pos, target, radius: float) -> tuple[float, float] | None:
    """The part (beta_in, beta_out) of the straight line from ``lift_pos`` to ``target`` (the
    blend b from 0 to 1) over the obstacle rectangle ``patch`` grown by ``radius`` [m] (slabs);
    None where the line misses it."""
    x0, y0 = float(lift_pos[0]), float(lift_pos[1])
    x1, y1 = float(target[0]), float(target[1])
    (cx, cy), (hx, hy) = patch.centre, patch.half
    lo, hi = 0.0, 1.0
    for start, delta, centre, half in ((x0, x1 - x0, cx, hx + radius),
                                       (y0, y1 - y0, cy, hy + radius)):
        if delta == 0.0:
            if abs(start - centre) > half:
                return None
            continue
        a, b = (centre - half - start) / delta, (centre + half - start) / delta
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return (lo, hi) if lo <= hi else None


def obstacle_swing_shape(terrain, lift_pos: np.ndarray, target: np.ndarray,
                         swing_height: float, radius: float) -> SwingShape | None:
    """The shape of a swing from ``lift_pos`` to ``target`` (3,) [m] whose path crosses an
    obstacle (None if it crosses none): the flat floor's quartic lift ``swing_height`` plus the
    bump e l_p(s) of :mod:`~bid_wbc.template.swing` peaking at the time s_p the foot is over the
    middle of the (highest) obstacle it crosses (within :data:`PEAK_RANGE`), e the least for
    which the sole (``radius`` [m]) keeps the flat floor's clearance ``swing_height`` l(s) above
    the ground along the path, sampled, and :data:`OBSTACLE_CLEARANCE` more at the obstacle's
    faces exactly (over the obstacle the bump and the straight blend leave the sole lowest
    there)."""
    crossed = None
    for patch in terrain.obstacles:
        crossing = _crossing(patch, lift_pos, target, radius)
        if crossing is not None and (crossed is None or patch.height > crossed[0].height):
            crossed = (patch, crossing)
    if crossed is None:
        return None
    patch, (beta_in, beta_out) = crossed
    low, high = PEAK_RANGE
    peak = min(max(inverse_blend(0.5 * (beta_in + beta_out)), low), high)
    bump = _bump_samples(peak)
    z0, z1 = float(lift_pos[2]), float(target[2])
    ground = ground_under_path(terrain, lift_pos, target, radius)
    need = float(np.max((ground - (z0 + (z1 - z0) * _BLEND) - TOLERANCE) / bump))
    for beta in (beta_in, beta_out):
        s = inverse_blend(beta)
        if 0.0 < s < 1.0:
            need = max(need, (patch.height + OBSTACLE_CLEARANCE - (z0 + (z1 - z0) * beta))
                       / lift_profile(s, peak)[0])
    return SwingShape(swing_height, PAPER_WINDOW, max(need, 0.0), peak)


def terrain_swing_shape(terrain, sole_radius: float | None, lift_pos: np.ndarray,
                        target: np.ndarray, swing_height: float) -> SwingShape:
    """The shape of a swing on terrain from ``lift_pos`` to ``target`` (3,) [m]: over an
    obstacle the flat floor's lift and a bump over the obstacle (:func:`obstacle_swing_shape`,
    the foot a disc of ``sole_radius`` [m], or a point if None); else a sole clears the
    ground under its path, rising first where a rim lies near its lift-off
    (:func:`swing_shape`); else the massless foot (no sole) clears what lies under its path on
    terrain with obstacles (:func:`swing_lift`), and elsewhere the height difference to its
    target as well as ``swing_height``: h = swing_height + |z_target - z_lift|."""
    if terrain.obstacles:
        over = obstacle_swing_shape(terrain, lift_pos, target, swing_height,
                                    0.0 if sole_radius is None else sole_radius)
        if over is not None:
            return over
    if sole_radius is not None:
        return swing_shape(terrain, lift_pos, target, swing_height, sole_radius)
    if terrain.obstacles:
        return SwingShape(swing_lift(terrain, lift_pos, target, swing_height, 0.0))
    return SwingShape(swing_height + abs(float(target[2]) - float(lift_pos[2])))
