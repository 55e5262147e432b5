"""Post-processing of run logs: apexes, touch-down crossings, stance intervals, CMP.

Everything here is computed from the logged states with the ballistic flight equations (3)-(4),
independently of the planner, so tests and figures can hold the template to it.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class Interval(NamedTuple):
    """Ticks [start, stop) of one phase."""

    start: int
    stop: int


def phase_intervals(phase: np.ndarray, value: int) -> list[Interval]:
    """Maximal runs of ticks with ``phase == value``."""
    mask = np.concatenate(([False], phase == value, [False]))
    edges = np.flatnonzero(np.diff(mask.astype(np.int8)))
    return [Interval(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]


def flight_apexes(log: dict, gravity: float) -> np.ndarray:
    """Apex height z + zdot^2 / (2 g) [m] of each flight with no external force, from the first
    flight tick's state (the ballistic apex, exact for a force-free flight)."""
    apexes = []
    for start, stop in phase_intervals(log["phase"], 0):
        if start == 0 or np.any(log["f_ext"][start:stop] != 0.0):
            continue
        z, zdot = log["com_pos"][start, 2], log["com_vel"][start, 2]
        apexes.append(z + zdot * zdot / (2.0 * gravity))
    return np.array(apexes)


class Crossing(NamedTuple):
    """The CoM passing a height while descending: time [s], position (3,), velocity (3,), the
    leg that touches down next, and the nominal joystick position (2,) and heading there."""

    t: float
    pos: np.ndarray
    vel: np.ndarray
    leg: int
    joystick_pos: np.ndarray
    joystick_yaw: float


def touchdown_crossings(log: dict, z_td: float, gravity: float) -> list[Crossing]:
    """Where each flight's ballistic CoM passes ``z_td`` going down, interpolated within the
    tick before the touch-down (3)-(4); the joystick path is interpolated linearly."""
    crossings = []
    t, pos, vel = log["t"], log["com_pos"], log["com_vel"]
    dt = float(t[1] - t[0])
    for start, stop in phase_intervals(log["stance_leg"] >= 0, True):
        k = start - 1
        if k < 1 or log["phase"][k] != 0:
            continue
        z, zdot = pos[k, 2], vel[k, 2]
        # solve z + zdot tau - g tau^2 / 2 = z_td for the root in [0, dt]
        disc = zdot * zdot + 2.0 * gravity * (z - z_td)
        if disc < 0:
            continue
        tau = (zdot + math.sqrt(disc)) / gravity
        if not -1e-9 <= tau <= dt * (1 + 1e-6):
            continue
        w = tau / dt
        cpos = pos[k] + vel[k] * tau
        cpos[2] = z_td
        cvel = vel[k].copy()
        cvel[2] -= gravity * tau
        jpos = (1 - w) * log["joystick_pos"][k] + w * log["joystick_pos"][k + 1]
        jyaw = (1 - w) * log["joystick_yaw"][k] + w * log["joystick_yaw"][k + 1]
        crossings.append(Crossing(float(t[k] + tau), cpos, cvel, int(log["stance_leg"][start]),
                                  jpos, float(jyaw)))
    return crossings


def sway_target(crossing: Crossing, sway_offset: float) -> np.ndarray:
    """Nominal joystick position plus the sway offset towards the touching-down leg (2,)."""
    sign = 1.0 if crossing.leg == 0 else -1.0
    yaw = crossing.joystick_yaw
    return crossing.joystick_pos + sign * sway_offset * np.array([-math.sin(yaw), math.cos(yaw)])


def cmp_points(log: dict, z_floor: float = 0.0, force: str = "f_leg") -> np.ndarray:
    """Ground intersection (CMP) of the logged force line through the CoM (21), (N, 2) [m];
    NaN where the vertical force is not positive."""
    f = log[force]
    pos = log["com_pos"]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(f[:, 2:3] > 0, f[:, :2] / f[:, 2:3], np.nan)
    return pos[:, :2] - ratio * (pos[:, 2:3] - z_floor)
