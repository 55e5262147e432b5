"""One planned stance: vertical (8)-(17), the flight after it (5)-(7), horizontal (18)-(27)."""
from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np

from ..config import TemplateParams
from ..floats import floats, new_named_tuple as _new
from .flight import time_to_touchdown, touchdown_height
from .horizontal import CmpNodes, FocusMoments, focus_moments, focus_with
from .polynomials import acceleration_row, position_row, position_rows, velocity_row
from .reach import FootholdFn
from .vertical import VerticalPlan, plan_vertical


TargetFn = Callable[[float, int], np.ndarray]
"""(absolute touch-down time [s], leg) -> desired CoM position (2,) [m] at that touch-down
(:func:`plan_stance_floats` also takes a tuple of two Python floats)."""


class StanceGround(NamedTuple):
    """Ground heights [m] for one stance on terrain: ``stance``, under its foot (the plane of the
    CMP (21) and the foot's z), and ``next``, under the next foot target (the touch-down height
    (7) of the following flight is measured from it).  The apex (15) of the following flight is
    ``apex_height`` (default Delta z_apex,des) above the highest of the two and of ``over``, the
    top of an obstacle the flight crosses (:attr:`apex`): a step up or a hurdle raises it."""

    stance: float
    next: float
    apex_height: float | None = None
    over: float = -math.inf

    @property
    def apex(self) -> float:
        """The ground the apex height Delta z_apex,des is measured from [m]."""
        return max(self.stance, self.next, self.over)


class StancePlan(NamedTuple):
    """A planned stance of ``leg`` starting at absolute time ``t_start`` [s].

    ``coeffs`` (3, 6): x, y, z polynomials in t_s (2); ``foot`` (3,): mean CMP, the foot target
    (Sec. III-E); ``cmp_rms`` (x, y): RMS CMP deviation [m]; take-off state; ``flight_time`` T_f
    and ``dz_touchdown`` of the following flight; ``target_next`` (2,): the CoM position required
    at the next touch-down (18); ``ground``: the ground heights it was planned for on terrain
    (None on the flat floor).
    """

    leg: int
    t_start: float
    stance_time: float
    coeffs: np.ndarray
    foot: np.ndarray
    cmp_rms: tuple[float, float]
    takeoff_pos: np.ndarray
    takeoff_vel: np.ndarray
    flight_time: float
    dz_touchdown: float
    target_next: np.ndarray
    ground: StanceGround | None = None

    @property
    def t_takeoff(self) -> float:
        """Absolute take-off time [s]."""
        return self.t_start + self.stance_time

    @property
    def t_next_touchdown(self) -> float:
        """Absolute time of the touch-down after this stance's flight [s]."""
        return self.t_start + self.stance_time + self.flight_time

    def next_touchdown_state(self, gravity: float) -> tuple[np.ndarray, np.ndarray]:
        """CoM position and velocity at the next touch-down (ballistic flight (3), (4))."""
        pos, vel = self.next_touchdown_floats(gravity)
        return np.array(pos), np.array(vel)

    def next_touchdown_floats(self, gravity: float) -> tuple[tuple, tuple]:
        """:meth:`next_touchdown_state` as two tuples (x, y, z) of Python floats [m], [m/s]."""
        tf = self.flight_time
        x, y, z = self.takeoff_pos.tolist()
        xdot, ydot, zdot = self.takeoff_vel.tolist()
        return ((x + xdot * tf, y + ydot * tf, z + zdot * tf - 0.5 * gravity * tf * tf),
                (xdot, ydot, zdot - gravity * tf))

    def com_acceleration(self, t_s: float) -> np.ndarray:
        """Planned CoM acceleration (3,) [m/s^2] at time in stance ``t_s`` (F_CoM,des / m, (28))."""
        return self.coeffs @ acceleration_row(t_s)

    def mean_com_acceleration(self, t0: float, t1: float, dt: float) -> np.ndarray:
        """Mean planned CoM acceleration over the tick [t0, t0 + dt] [m/s^2], zero beyond T_s.

        The exact integral of (28) over the tick divided by dt, not (28) at t0 (which
        would leave a per-tick error that accumulates over the stance):
        (v(t1) - v(t0)) / dt with t1 = min(t0 + dt, T_s).
        """
        return np.array(self.mean_com_acceleration_xyz(t0, t1, dt))

    def mean_com_acceleration_xyz(self, t0: float, t1: float,
                                  dt: float) -> tuple[float, float, float]:
        """:meth:`mean_com_acceleration` as three floats (x, y, z) [m/s^2], the same numbers."""
        # velocity_row(t1) - velocity_row(t0), entry by entry; ndarray.dot: the BLAS product of
        # np.dot and @, with less call overhead; then / dt entry by entry
        rows = (0.0, 0.0, 2.0 * t1 - 2.0 * t0, 3.0 * t1 * t1 - 3.0 * t0 * t0,
                4.0 * t1**3 - 4.0 * t0**3, 5.0 * t1**4 - 5.0 * t0**4)
        ax, ay, az = self.coeffs.dot(np.array(rows)).tolist()
        return ax / dt, ay / dt, az / dt

    def com_path(self, n: int) -> np.ndarray:
        """The planned stance CoM path sampled at n points, (n, 3) [m]."""
        return position_rows(np.linspace(0.0, self.stance_time, n)) @ self.coeffs.T

    def com_state(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Planned CoM position and velocity (3,) at time in stance ``t_s``."""
        return self.coeffs @ position_row(t_s), self.coeffs @ velocity_row(t_s)


class StanceVertical(NamedTuple):
    """What a stance plan takes from its vertical touch-down state (z_TD, zdot_TD) alone: the
    vertical plan (8)-(17), the touch-down height (7) and time T_f (5), (6) of the flight after
    it, and the vertical part of the focusing (:class:`~bid_wbc.template.horizontal.FocusMoments`)."""

    vertical: VerticalPlan
    dz_touchdown: float
    flight_time: float
    focus: FocusMoments


def stance_vertical(params: TemplateParams, nodes: CmpNodes, z_td: float, zdot_td: float,
                    z_stance: float, z_next: float, z_apex: float) -> StanceVertical:
    """The :class:`StanceVertical` of a stance from the touch-down height ``z_td`` [m] and
    vertical velocity ``zdot_td`` [m/s], on the ground ``z_stance`` [m], with the next ground
    ``z_next`` [m] and the apex height ``z_apex`` [m] (15) of the flight after it."""
    g, T = params.gravity, params.stance_time
    vertical = plan_vertical(z_td, zdot_td, T, z_apex, g)
    dz_td = touchdown_height(vertical.z_takeoff, vertical.zdot_takeoff, z_next,
                             params.touchdown_height, params.apex_td_min, g)  # (7)
    flight_time = time_to_touchdown(vertical.z_takeoff, vertical.zdot_takeoff,
                                    z_next + dz_td, g)  # (5), (6)
    return _new(StanceVertical, (vertical, dz_td, flight_time,  # StanceVertical(...), faster
                                 focus_moments(vertical.coeffs, flight_time, nodes, z_stance)))


class VerticalMemo:
    """Kept :class:`StanceVertical` values on the flat floor for one ``params`` and ``nodes``.

    A :class:`StanceVertical` is a pure function of (z_TD, zdot_TD) there, and the same vertical
    touch-down state comes back to the bit many times in a run (the previews of the stance
    ticks, flight ticks whose predicted touch-down rounds the same): in the paper's 12 s default
    run 2,642 distinct ones among 22,525 planned stances.  A state is kept by its two floats (a
    zero, whose sign the key does not hold, is never kept); at ``size`` states all are dropped.
    """

    def __init__(self, params: TemplateParams, nodes: CmpNodes, size: int = 1024):
        self.params = params
        self.nodes = nodes
        self.size = size
        self._kept: dict[tuple[float, float], StanceVertical] = {}

    def get(self, z_td: float, zdot_td: float) -> StanceVertical:
        """The :class:`StanceVertical` from (``z_td`` [m], ``zdot_td`` [m/s]) on the flat
        floor ``template.z_floor`` (:func:`stance_vertical`); raises what it raises."""
        key = (z_td, zdot_td)
        kept = self._kept.get(key)
        if kept is None:
            p = self.params
            kept = stance_vertical(p, self.nodes, z_td, zdot_td, p.z_floor, p.z_floor,
                                   p.z_apex_des)
            if z_td and zdot_td:
                if len(self._kept) >= self.size:
                    self._kept.clear()
                self._kept[key] = kept
        return kept


def plan_stance(params: TemplateParams, nodes: CmpNodes, leg: int, t_start: float,
                pos_td: np.ndarray, vel_td: np.ndarray, target_fn: TargetFn,
                ground: StanceGround | None = None,
                foothold: FootholdFn | None = None,
                memo: VerticalMemo | None = None,
                target: np.ndarray | None = None) -> StancePlan:
    """Plan the stance of ``leg`` that starts at ``t_start`` from the touch-down state.

    Vertical first (8)-(17), then the flight time T_f of the following flight from the take-off
    state via (5)-(7), then x and y (18)-(27) towards ``target_fn(t_next_td, next leg)``.

    On terrain, ``ground`` gives the ground heights (:class:`StanceGround`; None: the flat
    floor ``template.z_floor``), and ``foothold`` may move the foot: when the mean CMP (22) of
    the plan lies elsewhere than ``foothold(cmp_mean)``, the next touch-down position
    chi_TD,2,des of (18) is chosen so that the mean CMP lands on the foothold.  The mean CMP is
    affine in chi_TD,2,des (p~_chi of (27) is linear in it, and so is (22)), with the same slope
    for x and y, so one probe plan gives the slope and a third plan the exact solution.

    ``memo``: a :class:`VerticalMemo` of the same ``params`` and ``nodes`` (the flat floor), to
    take the vertical part of the plan from; the plan is the same.  ``target``: the value of
    ``target_fn(t_next_td, next leg)`` when the caller has it already (it is not asked again).
    """
    x_td, y_td, z_td = floats(pos_td)
    xdot_td, ydot_td, zdot_td = floats(vel_td)
    return plan_stance_floats(params, nodes, leg, t_start, (x_td, y_td, z_td),
                              (xdot_td, ydot_td, zdot_td), target_fn, ground, foothold, memo,
                              target)


def plan_stance_floats(params: TemplateParams, nodes: CmpNodes, leg: int, t_start: float,
                       pos_td: tuple[float, float, float], vel_td: tuple[float, float, float],
                       target_fn: TargetFn, ground: StanceGround | None = None,
                       foothold: FootholdFn | None = None, memo: VerticalMemo | None = None,
                       target: np.ndarray | None = None) -> StancePlan:
    """:func:`plan_stance` from the touch-down state as Python floats: ``pos_td`` [m] and
    ``vel_td`` [m/s] are tuples of three floats each (the planner's own touch-down states);
    ``target_fn`` and ``target`` may give the target as a tuple (x, y) of Python floats."""
    T = params.stance_time
    x_td, y_td, z_td = pos_td
    xdot_td, ydot_td, zdot_td = vel_td
    if ground is None:
        z_stance = params.z_floor
        if memo is not None and memo.params is params and memo.nodes is nodes:
            # memo.get(z_td, zdot_td), its kept values looked up here first
            vertical, dz_td, flight_time, focus = memo._kept.get((z_td, zdot_td)) \
                or memo.get(z_td, zdot_td)
        else:
            vertical, dz_td, flight_time, focus = stance_vertical(
                params, nodes, z_td, zdot_td, z_stance, z_stance, params.z_apex_des)
    else:
        z_stance = ground.stance
        z_apex = ground.apex + (params.apex_height if ground.apex_height is None
                                else ground.apex_height)
        vertical, dz_td, flight_time, focus = stance_vertical(params, nodes, z_td, zdot_td,
                                                              z_stance, ground.next, z_apex)
    if target is None:
        target = target_fn(t_start + T + flight_time, 1 - leg)
    x_target, y_target = target if type(target) is tuple else floats(target)
    (cx, cy), cmp_mean, cmp_rms = focus_with(focus, x_td, y_td, xdot_td, ydot_td,
                                             x_target, y_target)
    if foothold is not None:
        goal_x, goal_y = foothold(cmp_mean)
        # a foothold at the mean CMP itself misses by zero (the common case: no arrays)
        miss = None if goal_x == cmp_mean[0] and goal_y == cmp_mean[1] else \
            np.array((goal_x, goal_y), dtype=float) - np.array(cmp_mean)
        if miss is not None and miss @ miss > 1e-24:
            # d cmp_mean / d chi_TD,2,des, the same for x and y: probe with target + 1 m
            probe_target = np.asarray(target) + 1.0
            _, probe, _ = focus_with(focus, x_td, y_td, xdot_td, ydot_td,
                                     float(probe_target[0]), float(probe_target[1]))
            slope = probe[0] - cmp_mean[0]
            target = np.asarray(target) + miss / slope
            x_target, y_target = float(target[0]), float(target[1])
            (cx, cy), cmp_mean, cmp_rms = focus_with(focus, x_td, y_td, xdot_td, ydot_td,
                                                     x_target, y_target)
    # the plan's arrays from one conversion, as views of it: the coefficient rows x, y, z, the
    # foot (x, y, z) and the next touch-down target (x, y)
    arrays = np.array(cx + cy + vertical.coeffs + (cmp_mean[0], cmp_mean[1], z_stance,
                                                   x_target, y_target))
    coeffs = arrays[:18].reshape(3, 6)
    takeoff = coeffs.dot(nodes.end_rows)  # (3, 2): position and velocity at t_s = T_s
    return _new(StancePlan, (leg, t_start, T, coeffs, arrays[18:21], cmp_rms, takeoff[:, 0],
                             takeoff[:, 1], flight_time, dz_td, arrays[21:], ground))
