"""What the Raibert controller expects of the next steps: touch-downs, foot placements,
lift-offs, and the CoM path drawn from them.

The controller plans nothing; these predictions only report its expectations (the log's
``foot_targets`` and ``com_td_target``, the viewer's planned path):

* **Touch-down** (ballistic flight, BID eqs. (3), (4), (6)): the foot of the next leg is held at
  the placement offset p (:func:`~bid_wbc.baseline.placement.foot_offset`) at the rest length
  r0 below the CoM, so the flight ends when the CoM falls to z_TD = z_floor + sqrt(r0^2 - |p|^2);
  the time to it is Delta t_TD of (6) and the CoM there follows from (3), (4).  The offset
  depends on the velocity (constant in a force-free flight) and on the heading at touch-down,
  psi + psi_dot Delta t_TD (two fixed-point passes).
* **Lift-off** (Raibert's symmetric stance, 1986): the CoM path of a stance is
  symmetric about the foot: the CoM lifts off at the mirror image of its touch-down point,
  c_LO,xy = 2 p_foot,xy - c_TD,xy, z_LO = z_TD, after the stance time T_s, with the horizontal
  velocity the placement law aims at (v_des of :func:`~bid_wbc.baseline.placement.desired_velocity`)
  and the vertical velocity of the design apex, sqrt(2 g (z_apex,des - z_LO)).
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np

from ..template.flight import time_to_touchdown
from .placement import leg_height

OffsetFn = Callable[[np.ndarray, float, int], np.ndarray]
"""(CoM velocity (3,), horizon [s], leg) -> placement offset (2,) [m] at that touch-down."""


class PredictedStep(NamedTuple):
    """One expected step of ``leg``: touch-down time [s], CoM position and velocity (3,) there,
    the foot (3,) on the floor, and the expected lift-off time, CoM position and velocity."""

    leg: int
    t_touchdown: float
    com_td: np.ndarray
    vel_td: np.ndarray
    foot: np.ndarray
    t_liftoff: float
    com_lo: np.ndarray
    vel_lo: np.ndarray


def ballistic(pos: np.ndarray, vel: np.ndarray, duration: float,
              gravity: float) -> tuple[np.ndarray, np.ndarray]:
    """CoM position and velocity after ``duration`` [s] of force-free flight, (3), (4)."""
    pos = np.array(pos, dtype=float) + np.asarray(vel, dtype=float) * duration
    pos[2] -= 0.5 * gravity * duration * duration
    vel = np.array(vel, dtype=float)
    vel[2] -= gravity * duration
    return pos, vel


def predict_touchdown(pos: np.ndarray, vel: np.ndarray, leg: int, offset_fn: OffsetFn,
                      leg_length: float, z_floor: float,
                      gravity: float) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Time to touch-down [s], CoM position and velocity there (3,), and the foot (3,) of
    ``leg``, for a force-free flight from ``pos``, ``vel`` (the module docstring)."""
    horizon = 0.0
    for _ in range(2):
        offset = offset_fn(vel, horizon, leg)
        z_td = z_floor + leg_height(offset, leg_length)
        horizon = time_to_touchdown(float(pos[2]), float(vel[2]), z_td, gravity)
    offset = offset_fn(vel, horizon, leg)
    com, com_vel = ballistic(pos, vel, horizon, gravity)
    foot = np.array((com[0] + offset[0], com[1] + offset[1], z_floor))
    return horizon, com, com_vel, foot


def symmetric_liftoff(com_td: np.ndarray, foot: np.ndarray, aim_vel: np.ndarray,
                      apex_z: float, gravity: float) -> tuple[np.ndarray, np.ndarray]:
    """Expected lift-off CoM position and velocity (3,) of a stance from touch-down point
    ``com_td`` on ``foot`` (the module docstring); ``aim_vel`` (2,): world horizontal velocity
    the placement law aims at; ``apex_z``: absolute design apex height [m]."""
    pos = np.array((2.0 * foot[0] - com_td[0], 2.0 * foot[1] - com_td[1], com_td[2]))
    vz = math.sqrt(2.0 * gravity * max(apex_z - float(com_td[2]), 0.0))
    return pos, np.array((float(aim_vel[0]), float(aim_vel[1]), vz))


def stance_path(com_td: np.ndarray, com_lo: np.ndarray, compression: float, n: int,
                start: float = 0.0) -> np.ndarray:
    """A drawing of a stance's CoM path (n, 3) [m] from the fraction ``start`` of the stance on:
    the straight line from touch-down to lift-off, lowered by ``compression`` 4 s (1 - s)
    (deepest mid-stance), s from ``start`` to 1."""
    s = np.linspace(min(max(start, 0.0), 1.0), 1.0, n)[:, None]
    path = (1.0 - s) * np.asarray(com_td, dtype=float) + s * np.asarray(com_lo, dtype=float)
    path[:, 2] -= compression * 4.0 * s[:, 0] * (1.0 - s[:, 0])
    return path


def ballistic_path(pos: np.ndarray, vel: np.ndarray, duration: float, gravity: float,
                   n: int) -> np.ndarray:
    """The force-free flight from ``pos``, ``vel`` sampled at n points over ``duration`` [s]."""
    s = np.linspace(0.0, max(duration, 0.0), n)[:, None]
    path = np.asarray(pos, dtype=float) + np.asarray(vel, dtype=float) * s
    path[:, 2] -= 0.5 * gravity * s[:, 0] ** 2
    return path


def peak_compression(mass: float, gravity: float, stiffness: float, drop: float) -> float:
    """Largest compression delta [m] of a linear leg spring landed on after falling ``drop``
    [m] onto it (vertical): k delta^2 / 2 = m g (drop + delta)."""
    weight = mass * gravity
    return (weight + math.sqrt(weight * weight + 2.0 * stiffness * weight * max(drop, 0.0))) / stiffness
