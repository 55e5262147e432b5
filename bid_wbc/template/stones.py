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


def nearest_stone(terrain, x: float, y: float) -> int:
    """Index of the stone whose rim is nearest to (x, y) (inside counts as negative)."""
    return int(np.argmin([patch.signed_distance(x, y) for patch in terrain.patches]))


def _stone(terrain, i: int):
    return terrain.patches[min(i, len(terrain.patches) - 1)]


def _apex(params: TemplateParams, terrain, i: int, z_td: float, zdot_td: float,
          speed: float) -> float | None:
    here, there = _stone(terrain, i), _stone(terrain, i + 1)
    if not speed > 0.0 or there is here:
        return None
    ground = StanceGround(here.height, there.height)
    return apex_for_flight_time(params, z_td, zdot_td, ground,
                                (there.centre[0] - here.centre[0]) / speed - params.stance_time)


def _ground(terrain, i: int, apex) -> StanceGround:
    return StanceGround(_stone(terrain, i).height, _stone(terrain, i + 1).height, apex)


def plan_on_stones(params: TemplateParams, nodes: CmpNodes, terrain, leg: int, t_start: float,
                   pos_td: np.ndarray, vel_td: np.ndarray, speed: float,
                   foot: np.ndarray | None = None, stone: int | None = None) -> StancePlan:
    """Plan a stance on stepping stones (module docstring).

    ``foot`` (3,): the measured foot of a stance that has touched down (its stone is the one
    under it and its mean CMP is put there); ``stone``: the stone of a previewed stance (default:
    the one nearest to the CoM half a stance after touch-down).
    """
    T, g = params.stance_time, params.gravity
    if foot is not None:
        stone = nearest_stone(terrain, float(foot[0]), float(foot[1]))
    elif stone is None:
        stone = nearest_stone(terrain, float(pos_td[0] + 0.5 * T * vel_td[0]),
                              float(pos_td[1] + 0.5 * T * vel_td[1]))
    apex = _apex(params, terrain, stone, float(pos_td[2]), float(vel_td[2]), speed)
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
    if foot is not None:
        fixed = (float(foot[0]), float(foot[1]))

        def foothold(cmp):
            return fixed
    else:
        def foothold(cmp):
            x, y = float(cmp[0]), float(cmp[1])
            if patch.signed_distance(x, y) <= -terrain.margin:
                return x, y
            return patch.nearest_inside(x, y, terrain.margin)
    return plan_stance(params, nodes, leg, t_start, pos_td, vel_td, lambda t, l: target,
                       ground, foothold)
