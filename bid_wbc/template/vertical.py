"""Vertical stance planning: quartic z(t_s) with four linear BCs and the apex height, (8)-(17).

The boundary conditions (8) are z(0) = z_TD, zdot(0) = zdot_TD, zddot(0) = -g, zddot(T_s) = -g
(zero vertical leg force at touch-down and take-off).  Their pseudo-inverse solution (10) is
p_z,0 = [z_TD, zdot_TD, -g/2, 0, 0] (it is orthogonal to the null space), the null-space vector
(11) is r_z = [0, 0, 0, -2 T_s, 1], and the free parameter p~_z follows in closed form from the
apex-height condition (16)-(17).
"""
from __future__ import annotations

import math
from typing import NamedTuple


from ..errors import NoPlanError


class VerticalPlan(NamedTuple):
    """A planned vertical stance: ``coeffs``, the six coefficients of z(t_s) [m] as floats
    (p5 = 0), and the take-off state [m], [m/s]."""

    coeffs: tuple[float, float, float, float, float, float]
    z_takeoff: float
    zdot_takeoff: float


def free_parameter(zdot_td: float, z_td: float, stance_time: float, z_apex_des: float,
                   gravity: float) -> float:
    """p~_z of (17): the root of (16) with positive take-off velocity.

    Raises :class:`NoPlanError` when (16) has no real root (apex unreachable from this state).
    """
    T, g = stance_time, gravity
    radicand = g * (g * T * T - 4.0 * zdot_td * T + 8.0 * (z_apex_des - z_td))
    if not radicand > g * g * T * T:
        # radicand <= (gT)^2 means no real root or a non-positive take-off velocity (13).
        raise NoPlanError(
            f"apex height {z_apex_des:.4g} m unreachable from touch-down z = {z_td:.4g} m, "
            f"zdot = {zdot_td:.4g} m/s (radicand of (17) = {radicand:.4g})",
            {"z_td": z_td, "zdot_td": zdot_td})
    p_tilde = (2.0 * zdot_td - g * T - math.sqrt(radicand)) / (4.0 * T**3)  # (17)
    if not p_tilde < 0.0:
        # zddot + g = 12 p~ t_s (t_s - T_s): the vertical leg force is positive only for p~ < 0
        raise NoPlanError(f"vertical leg force not positive from touch-down zdot = {zdot_td:.4g} m/s",
                          {"z_td": z_td, "zdot_td": zdot_td})
    return p_tilde


def plan_vertical(z_td: float, zdot_td: float, stance_time: float, z_apex_des: float,
                  gravity: float) -> VerticalPlan:
    """Vertical stance polynomial p_z = p_z,0 + r_z p~_z (9) meeting (8) and the apex (15)."""
    T = stance_time
    p_tilde = free_parameter(zdot_td, z_td, T, z_apex_des, gravity)
    coeffs = (z_td, zdot_td, -0.5 * gravity, -2.0 * T * p_tilde, p_tilde, 0.0)  # (9)
    z_to = z_td + zdot_td * T - 0.5 * gravity * T * T - p_tilde * T**4  # (12)
    zdot_to = zdot_td - gravity * T - 2.0 * p_tilde * T**3  # (13)
    return VerticalPlan(coeffs, z_to, zdot_to)
