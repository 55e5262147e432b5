"""The template on stepping stones: each stance aims its next touch-down so that the stance
after it stands on the next stone.

The stones are the path (the joystick gives only the running speed u = |v_joystick|); a stance
on stone i (centres c_i, ground z_i) plans as follows:

1. Flight length: the apex height of its flight is chosen so that T_s + T_f = (x_i+1 - x_i) / u
   (:func:`apex_for_flight_time`): a long gap gets a higher, longer
   flight; the ground of the apex and of the touch-down are the stones' tops (z_i, z_i+1).
2. Two-step dead-beat: the next touch-down position chi_TD,2,des of (18) is the one for which
   the *following* stance, planned from the touch-down state this stance leads to and aiming at
   chi_TD,3 = c_i+2 - u_i+2 T_s / 2 (the CoM half a stance before stone i+2, u_i+2 the mean
   velocity of that step), has its mean CMP (22) on the centre c_i+1.  The mean CMP of the
   following stance is affine in chi_TD,2,des (the touch-down state after a ballistic flight is
   affine in it, and so is (22)), with the same slope along x and y: two plans give the slope,
   a third the solution.
3. Foothold: when this stance's own mean CMP then lies outside its stone (less than
   ``terrain.margin`` inside the rim), the foothold correction of :func:`plan_stance` moves it
   to the nearest point of the stone (chi_TD,2,des chosen so that the mean CMP lands there).

After the last stone the runner stays on it (running in place).

A stone long enough for several strides (a start platform) is run on like flat ground first
(:func:`running_up`): the joystick's plan with footholds on the stone, while the next stone is
more than :data:`RUN_UP_STRIDES` strides ahead of the foot and another stride fits on this one.
A robot standing still cannot reach a stone 0.55 m ahead in one stance: it reaches the
running speed first.  The step off such a stone is timed from the foot, not the stone's centre.
"""
from __future__ import annotations

import numpy as np

from ..config import TemplateParams
from ..errors import NoPlanError
from .flight import time_to_touchdown, touchdown_height
from .horizontal import CmpNodes
from .stance import StanceGround, StancePlan, plan_stance
from .vertical import plan_vertical


APEX_RANGE = 0.5
"""Stepping stones: the apex may rise up to this much above the touch-down height [m]."""
RUN_UP_STRIDES = 1.5
"""The stones' plan takes over from the run-up on a long stone once the next stone lies within
this many strides of the foot [strides]."""


def stride_length(params: TemplateParams, speed: float) -> float:
    """The length [m] of a stride at ``speed`` u [m/s] with the design heights: u (T_s + T_f),
    T_f = 2 sqrt(2 (Delta z_apex,des - Delta z_TD,des) / g) (a flight from and to the
    touch-down height)."""
    rise = params.apex_height - params.touchdown_height
    return speed * (params.stance_time + 2.0 * float(np.sqrt(2.0 * rise / params.gravity)))


def _length(patch) -> float:
    """A stone's length along x [m]."""
    return 2.0 * (patch.radius if patch.radius is not None else patch.half[0])


def _long(patch, params: TemplateParams, speed: float) -> bool:
    """Whether a stone is longer than two strides at ``speed`` (a start platform)."""
    return _length(patch) > 2.0 * stride_length(params, speed)


def running_up(params: TemplateParams, terrain, pos_td: np.ndarray, vel_td: np.ndarray,
               speed: float, foot: np.ndarray | None = None) -> bool:
    """Whether the stance touching down at ``pos_td``, ``vel_td`` (its ``foot`` (3,) when
    measured) runs up on a long stone (module docstring): the next stone's centre more than
    :data:`RUN_UP_STRIDES` strides (:func:`stride_length` at ``speed``) ahead of the foot, and
    the foot a stride or more from this stone's far edge (less its margin)."""
    x, y = _foot_estimate(params, pos_td, vel_td, foot)
    stone = nearest_stone(terrain, x, y)
    here, there = _stone(terrain, stone), _stone(terrain, stone + 1)
    if there is here:
        return False
    stride = stride_length(params, speed)
    margin = terrain.margin if terrain.stone_margin is None else terrain.stone_margin[0]
    far_edge = here.centre[0] + 0.5 * _length(here) - margin
    return there.centre[0] - x > RUN_UP_STRIDES * stride and x + stride <= far_edge


def _foot_estimate(params: TemplateParams, pos_td: np.ndarray, vel_td: np.ndarray,
                   foot: np.ndarray | None) -> tuple[float, float]:
    """The foot of a stance (x, y) [m]: the measured ``foot``, else the CoM half a stance after
    its touch-down."""
    if foot is not None:
        return float(foot[0]), float(foot[1])
    half = 0.5 * params.stance_time
    return float(pos_td[0] + half * vel_td[0]), float(pos_td[1] + half * vel_td[1])


def flight_time_for_apex(params: TemplateParams, z_td: float, zdot_td: float,
                         ground: StanceGround) -> float:
    """T_f [s] of the flight after the stance planned from (z_td, zdot_td) for ``ground``
    (its apex height included): (8)-(17), then (5)-(7)."""
    g = params.gravity
    vertical = plan_vertical(z_td, zdot_td, params.stance_time,
                             ground.apex + ground.apex_height, g)
    dz_td = touchdown_height(vertical.z_takeoff, vertical.zdot_takeoff, ground.next,
                             params.touchdown_height, params.apex_td_min, g)
    return time_to_touchdown(vertical.z_takeoff, vertical.zdot_takeoff, ground.next + dz_td, g)


def apex_for_flight_time(params: TemplateParams, z_td: float, zdot_td: float,
                         ground: StanceGround, flight_time: float) -> float:
    """The apex height above ``ground.apex`` [m] whose flight lasts ``flight_time`` [s],
    clamped to Delta z_TD,des + Delta_apex,TD,min ... Delta z_TD,des + :data:`APEX_RANGE`.

    T_f grows with the apex; the root is bracketed and found by regula falsi (Illinois) to
    1e-7 s, a bisection step wherever the apex is unreachable from this touch-down."""
    lo = params.touchdown_height + params.apex_td_min
    hi = params.touchdown_height + APEX_RANGE

    def miss(apex: float) -> float:
        try:
            return flight_time_for_apex(params, z_td, zdot_td,
                                        ground._replace(apex_height=apex)) - flight_time
        except NoPlanError:
            return -np.inf  # unreachable from this touch-down: counts as too low
    f_lo, f_hi = miss(lo), miss(hi)
    if f_lo >= 0.0:
        return lo
    if f_hi <= 0.0:
        return hi
    side = 0
    mid = 0.5 * (lo + hi)
    for _ in range(40):
        if np.isfinite(f_lo):
            mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        else:
            mid = 0.5 * (lo + hi)
        f_mid = miss(mid)
        if abs(f_mid) < 1e-7 or hi - lo < 1e-9:
            break
        if f_mid < 0.0:
            lo, f_lo = mid, f_mid
            if side == -1:
                f_hi *= 0.5
            side = -1
        else:
            hi, f_hi = mid, f_mid
            if side == 1 and np.isfinite(f_lo):
                f_lo *= 0.5
            side = 1
    return mid


def _on_sole(foot: np.ndarray, room: tuple[float, float]):
    """The foothold function that keeps a mean CMP within ``room`` (x, y) [m] of the sensed
    ``foot`` (3,): on its sole (the foot turned to the path, +x)."""
    fx, fy = float(foot[0]), float(foot[1])
    rx, ry = room

    def foothold(cmp) -> tuple[float, float]:
        return (min(max(float(cmp[0]), fx - rx), fx + rx),
                min(max(float(cmp[1]), fy - ry), fy + ry))
    return foothold


def nearest_stone(terrain, x: float, y: float) -> int:
    """Index of the stone whose rim is nearest to (x, y) (inside counts as negative)."""
    return terrain.nearest_patch(x, y)


def _stone(terrain, i: int):
    return terrain.patches[min(i, len(terrain.patches) - 1)]


def _apex(params: TemplateParams, terrain, i: int, z_td: float, zdot_td: float,
          speed: float, x_from: float | None = None) -> float | None:
    """The apex height of the flight from stone ``i`` to the next: the step from the stone's
    centre (or from ``x_from`` [m]) to the next centre lasts its length / ``speed``."""
    here, there = _stone(terrain, i), _stone(terrain, i + 1)
    if not speed > 0.0 or there is here:
        return None
    ground = StanceGround(here.height, there.height)
    start = here.centre[0] if x_from is None else x_from
    return apex_for_flight_time(params, z_td, zdot_td, ground,
                                (there.centre[0] - start) / speed - params.stance_time)


def _ground(terrain, i: int, apex) -> StanceGround:
    return StanceGround(_stone(terrain, i).height, _stone(terrain, i + 1).height, apex)


def plan_on_stones(params: TemplateParams, nodes: CmpNodes, terrain, leg: int, t_start: float,
                   pos_td: np.ndarray, vel_td: np.ndarray, speed: float,
                   foot: np.ndarray | None = None, stone: int | None = None,
                   prior: tuple[float, float] | None = None,
                   near_foot=None) -> StancePlan:
    """Plan a stance on stepping stones (module docstring).

    ``foot`` (3,): the measured foot of a stance that has touched down (its stone is the one
    under it and its mean CMP is put there); ``stone``: the stone of a previewed stance (default:
    the one after the stone of ``prior`` (x, y) [m], the foot before it; without ``prior``, with
    a ``prior`` off the stones (the start) or on a long stone, the one nearest to the CoM half
    a stance after touch-down).
    """
    T, g = params.stance_time, params.gravity
    if foot is not None:
        stone = nearest_stone(terrain, float(foot[0]), float(foot[1]))
    elif stone is None:
        stone = nearest_stone(terrain, *_foot_estimate(params, pos_td, vel_td, None))
        if prior is not None:  # the stone after the prior foot's, unless that one is long
            before = nearest_stone(terrain, prior[0], prior[1])
            patch = terrain.patches[before]
            if patch.signed_distance(prior[0], prior[1]) <= 0.0 and \
                    not _long(patch, params, speed):
                stone = min(before + 1, len(terrain.patches) - 1)
    here = _stone(terrain, stone)
    # off a stone long enough to run up on, the step starts at the foot
    x_from = _foot_estimate(params, pos_td, vel_td, foot)[0] \
        if speed > 0.0 and _long(here, params, speed) else None
    apex = _apex(params, terrain, stone, float(pos_td[2]), float(vel_td[2]), speed, x_from)
    ground = _ground(terrain, stone, apex)
    centre_next = np.array(_stone(terrain, stone + 1).centre)
    centre_after = np.array(_stone(terrain, stone + 2).centre)
    apex_next = None  # the following stance's apex depends on its touch-down height only

    def follow_cmp(target: np.ndarray) -> tuple[StancePlan, np.ndarray]:
        nonlocal apex_next
        plan = plan_stance(params, nodes, leg, t_start, pos_td, vel_td, lambda t, l: target,
                           ground)
        pos2, vel2 = plan.next_touchdown_state(g)
        if apex_next is None:
            apex_next = _apex(params, terrain, stone + 1, float(pos2[2]), float(vel2[2]), speed)
        t2 = plan.t_next_touchdown

        def guide(t_td: float, _leg: int) -> np.ndarray:  # chi_TD,3 = c_i+2 - u T_s / 2
            u = (centre_after - centre_next) / (t_td - t2)
            return centre_after - 0.5 * T * u
        after = plan_stance(params, nodes, 1 - leg, t2, pos2, vel2, guide,
                            _ground(terrain, stone + 1, apex_next))
        return plan, after.foot[:2]

    base = centre_next - 0.5 * T * vel_td[:2]
    _, cmp0 = follow_cmp(base)
    _, cmp1 = follow_cmp(base + 1.0)
    slope = cmp1[0] - cmp0[0]
    target = base + (centre_next - cmp0) / slope
    patch = _stone(terrain, stone)
    if foot is not None and terrain.sole_cop is not None:
        foothold = _on_sole(foot, terrain.sole_cop)
    elif foot is not None and near_foot is not None:
        foothold = near_foot
    elif foot is not None:
        fixed = (float(foot[0]), float(foot[1]))

        def foothold(cmp):
            return fixed
    else:
        def foothold(cmp):
            x, y = float(cmp[0]), float(cmp[1])
            if terrain.stone_margin is None and patch.signed_distance(x, y) <= -terrain.margin:
                return x, y
            return patch.nearest_inside(x, y, terrain.margin, terrain.stone_margin)
    return plan_stance(params, nodes, leg, t_start, pos_td, vel_td, lambda t, l: target,
                       ground, foothold)
