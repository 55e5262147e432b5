"""The leg of the Raibert hopper: a spring along the leg with an energy-based thrust.

The massless leg pushes the CoM along the leg, from the foot to the CoM (u = (c - p_foot) / r,
r = |c - p_foot|), with a linear spring of rest length r0 (Raibert 1986: the leg
spring stores the landing energy and returns it; the thrust in the extension phase adds what
the hop needs):

* compression (from touch-down until the leg stops shortening, r_dot = u . c_dot < 0):
  F_leg = k (r0 - r) u;
* extension (from the bottom, the first tick with r_dot >= 0, until lift-off at r = r0):
  F_leg = k_e (r0 - r) u, with the extension stiffness k_e chosen at the bottom so that the leg
  releases the energy the hop needs.  At the bottom (leg compressed by delta = r0 - r_b) the
  mechanical energy is E_b = m |c_dot|^2 / 2 + m g (z - z_floor) + k delta^2 / 2; the lift-off
  (at r = r0, spring relaxed) that reaches the apex height Delta z_apex,des with the horizontal
  velocity v_aim the foot placement aims at after this stance
  (:func:`~bid_wbc.baseline.placement.desired_velocity` in the world frame) has
  E_des = m g Delta z_apex,des + m |v_aim|^2 / 2.  The extension releases
  k_e delta^2 / 2 = k delta^2 / 2 + (E_des - E_b), so
  k_e = k + 2 (E_des - E_b) / delta^2.
  This is Raibert's thrust during extension written as energy: the thrust work is
  (k_e - k) delta^2 / 2 = E_des - E_b (positive: energy added; negative: the leg brakes), and
  the force still falls to zero exactly at lift-off.  The released energy is kept at least
  m g (delta + h_min), h_min = :data:`MIN_HOP_FRACTION` (Delta z_apex,des - r0), so that the leg
  always lifts the CoM off (a vertical leg needs more than m g delta).

No force pulls (F_leg = max(., 0) along u); each tick's force is the spring force at the
mid-tick leg length (:func:`leg_force`).  The stance ends when the leg is back at its rest
length in extension (r >= r0), where the force reaches zero.
"""
from __future__ import annotations

import math

import numpy as np

MIN_HOP_FRACTION = 0.5
"""The extension releases at least the energy of a hop of this fraction of the design hop above
the rest length, Delta z_apex,des - r0 (a leg asked to remove energy still lifts off)."""


def leg_axis(com_pos: np.ndarray, foot: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit vector u (3,) from the foot to the CoM and the leg length r [m]."""
    d = np.asarray(com_pos, dtype=float) - foot
    r = math.sqrt(float(d @ d))
    return (d / r if r > 0.0 else np.array([0.0, 0.0, 1.0])), r


def leg_force(stiffness: float, rest_length: float, com_pos: np.ndarray, foot: np.ndarray,
              com_vel: np.ndarray | None = None, lead: float = 0.0) -> np.ndarray:
    """F_leg = max(k (r0 - r_lead), 0) u (3,) [N] on the CoM, for the current stiffness k [N/m]
    (k in compression, k_e in extension), along the leg u at ``com_pos``.

    r_lead = r + r_dot ``lead`` is the leg length ``lead`` seconds ahead (``com_vel`` gives
    r_dot = u . c_dot).  The loop holds each tick's force for the tick; with lead = dt / 2 the
    held force is the spring force of the mid-tick, so that it does the spring's work over the
    tick to second order in dt (the force at the tick's start lags the spring, adds
    (dt / 2) k r_dot^2 per unit time, about 4 J per stance at dt = 1 ms, and the thrust would
    have to brake it away).
    """
    u, r = leg_axis(com_pos, foot)
    if com_vel is not None and lead:
        r += lead * float(u @ np.asarray(com_vel, dtype=float))
    return max(stiffness * (rest_length - r), 0.0) * u


def mechanical_energy(mass: float, gravity: float, z_floor: float, com_pos: np.ndarray,
                      com_vel: np.ndarray, stiffness: float, compression: float) -> float:
    """E = m |c_dot|^2 / 2 + m g (z - z_floor) + k delta^2 / 2 [J]."""
    v = np.asarray(com_vel, dtype=float)
    return (0.5 * mass * float(v @ v) + mass * gravity * (float(com_pos[2]) - z_floor)
            + 0.5 * stiffness * compression * compression)


def liftoff_energy(mass: float, gravity: float, apex_height: float,
                   horizontal_vel: np.ndarray) -> float:
    """E_des = m g Delta z_apex,des + m |v_xy|^2 / 2 [J]: the lift-off energy of a flight whose
    apex is ``apex_height`` above the floor at the horizontal velocity ``horizontal_vel``."""
    v = np.asarray(horizontal_vel, dtype=float)[:2]
    return mass * gravity * apex_height + 0.5 * mass * float(v @ v)


def extension_stiffness(stiffness: float, compression: float, energy_deficit: float,
                        mass: float, gravity: float, min_hop: float) -> float:
    """k_e = k + 2 (E_des - E_b) / delta^2 [N/m], with the released energy k_e delta^2 / 2 kept
    at least m g (delta + ``min_hop``); k itself when the leg is not compressed (delta <= 0)."""
    if not compression > 1e-9:
        return stiffness
    released = 0.5 * stiffness * compression * compression + energy_deficit
    released = max(released, mass * gravity * (compression + min_hop))
    return 2.0 * released / (compression * compression)
