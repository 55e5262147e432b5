"""One planned stance: vertical (8)-(17), the flight after it (5)-(7), horizontal (18)-(27)."""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from ..config import TemplateParams
from .flight import time_to_touchdown, touchdown_height
from .horizontal import CmpNodes, focus_horizontal
from .polynomials import acceleration_row, position_row, position_rows, velocity_row
from .vertical import plan_vertical

TargetFn = Callable[[float, int], np.ndarray]
"""(absolute touch-down time [s], leg) -> desired CoM position (2,) [m] at that touch-down."""


class StancePlan(NamedTuple):
    """A planned stance of ``leg`` starting at absolute time ``t_start`` [s].

    ``coeffs`` (3, 6): x, y, z polynomials in t_s (2); ``foot`` (3,): mean CMP, the foot target
    (Sec. III-E); ``cmp_rms`` (x, y): RMS CMP deviation [m]; take-off state; ``flight_time`` T_f
    and ``dz_touchdown`` of the following flight; ``target_next`` (2,): the CoM position required
    at the next touch-down (18).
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
        tf = self.flight_time
        pos = self.takeoff_pos + self.takeoff_vel * tf
        pos[2] -= 0.5 * gravity * tf * tf
        vel = self.takeoff_vel.copy()
        vel[2] -= gravity * tf
        return pos, vel

    def com_acceleration(self, t_s: float) -> np.ndarray:
        """Planned CoM acceleration (3,) [m/s^2] at time in stance ``t_s`` (F_CoM,des / m, (28))."""
        return self.coeffs @ acceleration_row(t_s)

    def mean_com_acceleration(self, t0: float, t1: float, dt: float) -> np.ndarray:
        """Mean planned CoM acceleration over the tick [t0, t0 + dt] [m/s^2], zero beyond T_s.

        The exact integral of (28) over the tick divided by dt, not (28) at t0 (which
        would leave a per-tick error that accumulates over the stance):
        (v(t1) - v(t0)) / dt with t1 = min(t0 + dt, T_s).
        """
        return self.coeffs @ (velocity_row(t1) - velocity_row(t0)) / dt

    def com_path(self, n: int) -> np.ndarray:
        """The planned stance CoM path sampled at n points, (n, 3) [m]."""
        return position_rows(np.linspace(0.0, self.stance_time, n)) @ self.coeffs.T

    def com_state(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Planned CoM position and velocity (3,) at time in stance ``t_s``."""
        return self.coeffs @ position_row(t_s), self.coeffs @ velocity_row(t_s)


def plan_stance(params: TemplateParams, nodes: CmpNodes, leg: int, t_start: float,
                pos_td: np.ndarray, vel_td: np.ndarray, target_fn: TargetFn) -> StancePlan:
    """Plan the stance of ``leg`` that starts at ``t_start`` from the touch-down state.

    Vertical first (8)-(17), then the flight time T_f of the following flight from the take-off
    state via (5)-(7), then x and y (18)-(27) towards ``target_fn(t_next_td, next leg)``.
    """
    g, T = params.gravity, params.stance_time
    vertical = plan_vertical(float(pos_td[2]), float(vel_td[2]), T, params.z_apex_des, g)
    dz_td = touchdown_height(vertical.z_takeoff, vertical.zdot_takeoff, params.z_floor,
                             params.touchdown_height, params.apex_td_min, g)  # (7)
    flight_time = time_to_touchdown(vertical.z_takeoff, vertical.zdot_takeoff,
                                    params.z_floor + dz_td, g)  # (5), (6)
    next_leg = 1 - leg
    target = target_fn(t_start + T + flight_time, next_leg)
    (cx, cy), cmp_mean, cmp_rms = focus_horizontal(pos_td, vel_td, target, flight_time,
                                                   vertical.coeffs, nodes, params.z_floor)
    coeffs = np.array((cx, cy, vertical.coeffs))
    takeoff = coeffs @ nodes.end_rows  # (3, 2): position and velocity at t_s = T_s
    foot = np.array((cmp_mean[0], cmp_mean[1], params.z_floor))
    return StancePlan(leg, t_start, T, coeffs, foot, tuple(cmp_rms), takeoff[:, 0],
                      takeoff[:, 1], flight_time, dz_td, target)
