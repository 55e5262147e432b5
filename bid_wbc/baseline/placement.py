"""Raibert's foot placement, in the heading frame, with the alternating lateral sway.

Raibert (1986) places the foot, relative to the hip (here the CoM) at
touch-down, at

    x_f = v T_s / 2 + k_v (v - v_des)

per horizontal axis: v T_s / 2 is the *neutral point* (the foot under the middle of the CoM's
stance path, a symmetric stance that leaves v unchanged), and the offset k_v (v - v_des)
shifts the foot ahead of it to slow down (behind it to speed up).  Here v (2,) is the CoM's
horizontal velocity in the heading frame (x along the joystick heading psi, y to its left), T_s
the duration of the last stance (measured), v_des (2,) the desired velocity after the stance
and k_v [s] the placement gain.  The world offset is R(psi) x_f, limited to
|x_f| <= r0 sin(:data:`MAX_LEG_ANGLE`).

Lateral sway (the BID template's Delta x_com,TD, Sec. III-G): BID lands the CoM alternately
Delta x_com,TD to the left (left-foot touch-downs) and to the right of the nominal path.  The
Raibert controller gets the same alternation from its velocity law: after a stance of the left
foot the CoM should move right at V_sway, after a right stance left:

    v_des = (vx_cmd, vy_cmd - s_leg V_sway),  s_leg = +1 (left), -1 (right),
    V_sway = 2 Delta x_com,TD / T_f0,

with T_f0 = 2 sqrt(2 (Delta z_apex,des - r0) / g) the flight time of a hop in place.  The
lateral stance is then antisymmetric (vy from +V_sway to -V_sway about the foot, no net
displacement) and each flight carries the CoM V_sway T_f0 = 2 Delta x_com,TD across: the
touch-downs alternate Delta x_com,TD left and right of the mean path, as BID's do.
"""
from __future__ import annotations

import math

import numpy as np

from ..template.steering import sway_sign

MAX_LEG_ANGLE = math.radians(30.0)
"""The placement offset is limited to r0 sin(30 deg) [rad] (a leg leaning further would land
more than 0.13 r0 below its rest height)."""


def heading_rotation(yaw: float) -> np.ndarray:
    """R(psi) (2, 2): heading frame -> world frame (horizontal)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array(((c, -s), (s, c)))


def flight_time_in_place(apex_height: float, leg_length: float, gravity: float) -> float:
    """T_f0 = 2 sqrt(2 (Delta z_apex,des - r0) / g) [s]: the flight of a hop in place (touch-down
    and lift-off at the rest length r0 below the CoM)."""
    return 2.0 * math.sqrt(2.0 * max(apex_height - leg_length, 0.0) / gravity)


def sway_speed(sway_offset: float, flight_time: float) -> float:
    """V_sway = 2 Delta x_com,TD / T_f0 [m/s] (0 without sway or flight)."""
    return 2.0 * sway_offset / flight_time if flight_time > 0.0 else 0.0


def desired_velocity(cmd_vel: np.ndarray, leg: int, sway: float) -> np.ndarray:
    """v_des (2,) [m/s], heading frame, after a stance of ``leg``: the joystick velocity with
    the sway reversal (vy_cmd - s_leg V_sway)."""
    return np.array((float(cmd_vel[0]), float(cmd_vel[1]) - sway_sign(leg) * sway))


def placement_law(vel: np.ndarray, vel_des: np.ndarray, stance_time: float,
                  gain: float) -> np.ndarray:
    """x_f = v T_s / 2 + k_v (v - v_des) (2,) [m], heading frame (Raibert 1986)."""
    v = np.asarray(vel, dtype=float)[:2]
    return 0.5 * stance_time * v + gain * (v - np.asarray(vel_des, dtype=float)[:2])


def foot_offset(com_vel: np.ndarray, cmd_vel: np.ndarray, yaw: float, leg: int,
                stance_time: float, gain: float, sway: float, leg_length: float) -> np.ndarray:
    """World horizontal offset (2,) [m] of the foot of ``leg`` from the CoM at touch-down: the
    placement law in the heading frame psi = ``yaw``, rotated to the world and limited to
    r0 sin(MAX_LEG_ANGLE)."""
    rotation = heading_rotation(yaw)
    vel_heading = rotation.T @ np.asarray(com_vel, dtype=float)[:2]
    offset = rotation @ placement_law(vel_heading, desired_velocity(cmd_vel, leg, sway),
                                      stance_time, gain)
    limit = leg_length * math.sin(MAX_LEG_ANGLE)
    norm = math.hypot(offset[0], offset[1])
    return offset * (limit / norm) if norm > limit else offset


def leg_height(offset: np.ndarray, leg_length: float) -> float:
    """Height [m] of the CoM above a foot at horizontal ``offset`` with the leg at rest length:
    sqrt(r0^2 - |offset|^2)."""
    return math.sqrt(max(leg_length * leg_length - float(offset[0] ** 2 + offset[1] ** 2), 0.0))
