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
  stance's apex, a step up (a box) raises it by the step; a flight whose feet pass over an
  obstacle (the line from the stance's foothold to the next one crosses it,
  :meth:`~bid_wbc.terrain.Terrain.obstacle_top`) has its apex Delta z_apex,des above the
  obstacle's top when that is higher, so that legs of the touch-down length Delta z_TD,des
  clear it by Delta z_apex,des - Delta z_TD,des at the apex;
* each foot target moves to the nearest foothold (:meth:`Terrain.foothold`), and chi_TD,2,des of
  (18) is then chosen so that the stance's mean CMP (22) lands on it (:func:`plan_stance`).

Stepping stones plan in :mod:`bid_wbc.template.stones`.

These heights depend on the plan they shape (the foot target depends on T_f, T_f on the ground
under the foot target), so :func:`plan_on_terrain` iterates the plan to a fixed point (it stops
when the grounds repeat, at most :data:`MAX_ITERATIONS` plans).
"""
from __future__ import annotations

import math

import numpy as np

from ..config import TemplateParams
from ..errors import NoPlanError
from .horizontal import CmpNodes
from .reach import FootholdFn
from .stance import StanceGround, StancePlan, TargetFn, plan_stance
from .stones import plan_on_stones, running_up

MAX_ITERATIONS = 4


def next_foot_estimate(plan: StancePlan) -> tuple[float, float]:
    """Where the foot after ``plan`` will be, (x, y) [m]: chi_TD,2,des + chidot_TO T_s / 2."""
    half = 0.5 * plan.stance_time
    return (float(plan.target_next[0] + plan.takeoff_vel[0] * half),
            float(plan.target_next[1] + plan.takeoff_vel[1] * half))


def _on_foot(foot) -> FootholdFn:
    """The foothold function that puts a stance's mean CMP on the measured ``foot`` (x, y)."""
    fixed = (float(foot[0]), float(foot[1]))

    def foothold(cmp):
        return fixed
    return foothold


def plan_on_terrain(params: TemplateParams, nodes: CmpNodes, terrain, leg: int, t_start: float,
                    pos_td: np.ndarray, vel_td: np.ndarray, target_fn: TargetFn,
                    z_stance: float, z_next: float | None = None,
                    foot: np.ndarray | None = None, speed: float = 0.0,
                    prefer: bool = False, ahead: bool = False,
                    reach: FootholdFn | None = None,
                    prior: tuple[float, float] | None = None,
                    near_foot: FootholdFn | None = None) -> StancePlan:
    """Plan a stance on ``terrain`` (module docstring).

    ``z_stance`` [m]: the ground under the foot (a guess for a previewed stance, refined from its
    foothold); ``z_next``: a guess of the ground under the next foot (default ``z_stance``);
    ``foot`` (3,): the measured foot of a stance that has touched down (its mean CMP is put
    there and its ground is the foot's z); ``speed`` [m/s]: on stepping stones, the running
    speed u (0: keep the design apex height); ``prefer``: a foot target at an edge takes the side
    of height ``z_stance`` (makes a prediction that flips between two sides consistent);
    ``ahead``: a foot target at an edge takes the side ahead along the touch-down velocity
    (a robot's sole, whose wide edge band would otherwise send every other foot back onto the
    tread it left, :meth:`Terrain.foothold`); ``reach``: the leg's reach, applied to a mean CMP
    before the terrain's foothold; ``prior`` (x, y): the foot before this stance's
    (:meth:`Terrain.foothold`); ``near_foot``: with ``foot``, where the mean CMP may lie around
    the measured foot (default: on it).
    """
    if terrain.kind == "stones" and not running_up(params, terrain, pos_td, vel_td, speed, foot):
        return plan_on_stones(params, nodes, terrain, leg, t_start, pos_td, vel_td, speed, foot,
                              prior=prior, near_foot=near_foot)
    forward = (float(vel_td[0]), float(vel_td[1])) if ahead else None
    if foot is not None:
        z_stance = float(foot[2])
        foothold = near_foot if near_foot is not None else _on_foot(foot)
    else:
        side = z_stance if prefer else None

        def foothold(cmp):
            x, y = (float(cmp[0]), float(cmp[1])) if reach is None else reach(cmp)
            return terrain.foothold(x, y, side, forward, prior)[:2]
    z_next = z_stance if z_next is None else z_next
    over = -math.inf  # the top of an obstacle the following flight crosses
    plan = None
    for _ in range(MAX_ITERATIONS):
        try:
            plan = plan_stance(params, nodes, leg, t_start, pos_td, vel_td, target_fn,
                               StanceGround(z_stance, z_next, None, over), foothold)
        except NoPlanError:
            if plan is None:
                raise
            # no plan from this touch-down for the ground under the foot: report that ground
            # (the flight replan then predicts the touch-down for it)
            plan = plan._replace(foot=np.array((plan.foot[0], plan.foot[1], z_stance)))
            break
        new_stance = z_stance if foot is not None else \
            terrain.height(float(plan.foot[0]), float(plan.foot[1]))
        next_foot = terrain.foothold(*next_foot_estimate(plan), ahead=forward,
                                     prior=(float(plan.foot[0]), float(plan.foot[1])))
        new_next = next_foot[2]
        new_over = terrain.obstacle_top(plan.foot[:2], next_foot[:2])
        if params.obstacle_apex_height is not None and new_over > -math.inf:
            # the apex Delta z_apex,des above this ground is obstacle_apex_height above the top
            new_over += params.obstacle_apex_height - params.apex_height
        if new_stance == z_stance and new_next == z_next and new_over == over:
            break
        z_stance, z_next, over = new_stance, new_next, new_over
    return plan
