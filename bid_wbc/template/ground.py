"""The template on terrain: which ground each planned stance and flight is measured from.

On the flat floor every height of the template is measured from ``template.z_floor``.  On
terrain (a :class:`bid_wbc.terrain.Terrain`) the planner asks this module instead:

* a stance's ground z_g is the height under its foot: the measured foot at touch-down (the
  plant senses the contact where the foot really is), the terrain under the foothold for a
  previewed stance;
* the ground of the following touch-down z_g,2 is the terrain under the next foot target,
  estimated as the foothold nearest to chi_TD,2,des + chidot_TO T_s / 2 (the CoM at the next
  touch-down (18) plus half a stance of its take-off velocity: where the next mean CMP lies);
  the touch-down height Delta z_TD of (7) and the flight time (5), (6) are measured from it;
* the apex (15) of the flight is Delta z_apex,des above max(z_g, z_g,2): running down keeps the
  stance's apex, a step up (a box) raises it by the step;
* each foot target moves to the nearest foothold (:meth:`Terrain.foothold`), and chi_TD,2,des of
  (18) is then chosen so that the stance's mean CMP (22) lands on it (:func:`plan_stance`).

Stepping stones plan in :mod:`bid_wbc.template.stones`.

These heights depend on the plan they shape (the foot target depends on T_f, T_f on the ground
under the foot target), so :func:`plan_on_terrain` iterates the plan to a fixed point (it stops
when the grounds repeat, at most :data:`MAX_ITERATIONS` plans).
"""
from __future__ import annotations

import numpy as np

from ..config import TemplateParams
from ..errors import NoPlanError
from .flight import time_to_touchdown, touchdown_height
from .horizontal import CmpNodes
from .stance import StanceGround, StancePlan, TargetFn, plan_stance
from .vertical import plan_vertical

MAX_ITERATIONS = 4


def next_foot_estimate(plan: StancePlan) -> tuple[float, float]:
    """Where the foot after ``plan`` will be, (x, y) [m]: chi_TD,2,des + chidot_TO T_s / 2."""
    half = 0.5 * plan.stance_time
    return (float(plan.target_next[0] + plan.takeoff_vel[0] * half),
            float(plan.target_next[1] + plan.takeoff_vel[1] * half))


def plan_on_terrain(params: TemplateParams, nodes: CmpNodes, terrain, leg: int, t_start: float,
                    pos_td: np.ndarray, vel_td: np.ndarray, target_fn: TargetFn,
                    z_stance: float, z_next: float | None = None,
                    foot: np.ndarray | None = None, speed: float = 0.0,
                    prefer: bool = False) -> StancePlan:
    """Plan a stance on ``terrain`` (module docstring).

    ``z_stance`` [m]: the ground under the foot (a guess for a previewed stance, refined from its
    foothold); ``z_next``: a guess of the ground under the next foot (default ``z_stance``);
    ``foot`` (3,): the measured foot of a stance that has touched down (its mean CMP is put
    there and its ground is the foot's z); ``speed`` [m/s]: on stepping stones, the running
    speed u (0: keep the design apex height); ``prefer``: a foot target at an edge takes the side
    of height ``z_stance`` (makes a prediction that flips between two sides consistent).
    """
    if terrain.kind == "stones":
        from .stones import plan_on_stones

        return plan_on_stones(params, nodes, terrain, leg, t_start, pos_td, vel_td, speed, foot)
    if foot is not None:
        fixed = (float(foot[0]), float(foot[1]))
        z_stance = float(foot[2])

        def foothold(cmp):
            return fixed
    else:
        side = z_stance if prefer else None

        def foothold(cmp):
            return terrain.foothold(float(cmp[0]), float(cmp[1]), side)[:2]
    z_next = z_stance if z_next is None else z_next
    plan = None
    for _ in range(MAX_ITERATIONS):
        try:
            plan = plan_stance(params, nodes, leg, t_start, pos_td, vel_td, target_fn,
                               StanceGround(z_stance, z_next), foothold)
        except NoPlanError:
            if plan is None:
                raise
            # no plan from this touch-down for the ground under the foot: report that ground
            # (the flight replan then predicts the touch-down for it)
            plan = plan._replace(foot=np.array((plan.foot[0], plan.foot[1], z_stance)))
            break
        new_stance = z_stance if foot is not None else \
            terrain.height(float(plan.foot[0]), float(plan.foot[1]))
        new_next = terrain.foothold(*next_foot_estimate(plan))[2]
        if new_stance == z_stance and new_next == z_next:
            break
        z_stance, z_next = new_stance, new_next
    return plan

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
