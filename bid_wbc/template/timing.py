"""Stance time over speed: the stance time T_s of a planned stance from its touch-down speed.

The paper plans every stance with one T_s (0.15 s).  At speed a robot's leg sweeps
|chidot_TD| T_s under its hip in stance: biped3d at 5 m/s and 0.15 s sweeps 0.75 m, its foot
lands at its 0.4 m forward reach, the knee sits at its torque limit and it fell after 1.3 s at
5 m/s; with 0.13 s it runs there.  A ``stance_time_schedule`` of (speed [m/s], T_s [s]) pairs,
piecewise linear in the horizontal touch-down speed and constant beyond its ends, gives each
stance its own T_s, rounded to whole control periods; the polynomials (8)-(27) take any T_s.
Without a schedule (the paper) every stance has ``stance_time``.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..config import TemplateParams
from .horizontal import CmpNodes
from .stance import VerticalMemo


def scheduled(schedule, speed: float) -> float:
    """The value of ``schedule`` ((speed [m/s], value) pairs, speeds increasing) at the
    horizontal ``speed`` [m/s]: linear between pairs, the end values beyond them (T_s [s] of
    ``stance_time_schedule`` at the touch-down speed, the swing's landing speed [m/s] of
    ``flat_landing_speed_schedule`` at the CoM's)."""
    speeds = [v for v, _ in schedule]
    values = [t for _, t in schedule]
    return float(np.interp(speed, speeds, values))


class StanceTiming:
    """The (params, nodes, memo) a stance is planned with, by its touch-down velocity.

    ``params``, ``nodes``, ``memo``: the planner's own, for ``params.stance_time``; returned
    as they are without a schedule or where the schedule gives that stance time (so a run
    whose speed stays on the schedule's first value plans exactly as without one).  Other
    stance times get their own copies, built once each.
    """

    def __init__(self, params: TemplateParams, nodes: CmpNodes, memo: VerticalMemo,
                 dt: float):
        self.base = (params, nodes, memo)
        self.fixed = params.stance_time_schedule is None  # every stance: ``base``
        self.dt = dt
        self._base_ticks = round(params.stance_time / dt)
        self._kept: dict[int, tuple[TemplateParams, CmpNodes, VerticalMemo]] = {}

    def for_velocity(self, vel_td: np.ndarray) -> tuple[TemplateParams, CmpNodes, VerticalMemo]:
        """(params, nodes, memo) of a stance from touch-down velocity ``vel_td`` (2+,) [m/s]."""
        schedule = self.base[0].stance_time_schedule
        if schedule is None:
            return self.base
        speed = math.hypot(float(vel_td[0]), float(vel_td[1]))
        ticks = max(2, round(scheduled(schedule, speed) / self.dt))
        if ticks == self._base_ticks:
            return self.base
        kept = self._kept.get(ticks)
        if kept is None:
            params, nodes, _ = self.base
            stance_time = float(f"{ticks * self.dt:.12g}")
            params = replace(params, stance_time=stance_time)
            nodes = CmpNodes(stance_time, params.cmp_nodes)
            kept = self._kept[ticks] = (params, nodes, VerticalMemo(params, nodes))
        return kept
