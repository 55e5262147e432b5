"""Horizontal stance planning with force focusing, paper eqs. (18)-(27).

For chi in {x, y} the quintic chi(t_s) = t_chi^T(t_s) p_chi meets the five linear boundary
conditions (19): chi(0) = chi_TD, chidot(0) = chidot_TD, chiddot(0) = 0, chiddot(T_s) = 0 and
the CoM position at the next touch-down chi(T_s) + T_f chidot(T_s) = chi_TD,2,des (18).  The
remaining free parameter p~_chi of (20) is chosen to minimise the mean square deviation (25) of
the leg-force ground intersection point (CMP, (21)) from its mean (22).

Implementation notes:

* d(t_s) of (21) depends on the vertical plan only, so the cost (25) is exactly quadratic in
  p~_chi and its minimiser -beta / (2 alpha) of (27) is computed directly from the discretised
  alpha and beta (the paper's three samples (26) give the same numbers).
* The integrals (22) and (25) become weighted sums over n Gauss-Legendre nodes inside (0, T_s)
  (``template.cmp_nodes``).  For a planned stance f_chi / f_z is linear in t_s (both
  accelerations carry the factor t_s (t_s - T_s)), so chi_int(t_s) is a quintic whose value at
  t_s = 0 and T_s is the analytic limit of the 0/0 in (21).  The sums are therefore computed as
  quadratic forms a^T H b with the node moment matrix H = sum_k w_k t(t_k) t(t_k)^T
  precomputed once: the same numbers as evaluating (21) node by node, at a fraction of the cost;
  from n = 6 nodes on they equal the exact integrals.
* Any particular solution and any scaling of the null-space vector of (19) give the same
  optimum, so instead of the pseudo-inverse (10) and the vector (11) the solution set is written
  with (p4, p5) after eliminating p0..p3, and (18) is used to eliminate p4: the remaining free
  parameter p5 is a rescaled p~_chi.  A test compares the result with (10), (11), (26), (27)
  taken literally.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..floats import new_named_tuple as _new
from .polynomials import position_rows, velocity_rows


class CmpNodes:
    """Gauss-Legendre evaluation nodes of the focusing cost on (0, T_s), built once per T_s."""

    def __init__(self, stance_time: float, n_nodes: int):
        x, w = np.polynomial.legendre.leggauss(n_nodes)
        self.stance_time = stance_time
        self.times = 0.5 * stance_time * (x + 1.0)  # t_s,eval [s]
        self.weights = 0.5 * w  # normalised: sum = 1, so sums are (1/T_s) * integrals
        self.pos_rows = position_rows(self.times)  # (n, 6)
        # columns t^T(T_s) and t_dot^T(T_s): take-off position and velocity of a plan
        self.end_rows = np.column_stack((position_rows([stance_time])[0],
                                         velocity_rows([stance_time])[0]))
        # node moments H[i, j] = sum_k w_k t_k^(i + j): sums over the nodes of products of two
        # quintics a(t), b(t) are a^T H b (exact integrals / T_s for n >= 6 Gauss nodes)
        self.moments = self.pos_rows.T @ (self.pos_rows * self.weights[:, None])
        self.t_mean = float(self.moments[0, 1])  # mean of t_s over the nodes
        self.t_var = float(self.moments[1, 1]) - self.t_mean**2


class HorizontalPlan(NamedTuple):
    """Planned horizontal stance: ``coeffs`` (2, 6) of x(t_s), y(t_s) [m]; mean CMP (2,) [m]
    (the foot target, Sec. III-E); RMS deviation of the CMP from its mean (2,) [m]."""

    coeffs: np.ndarray
    cmp_mean: np.ndarray
    cmp_rms: np.ndarray


def plan_horizontal(pos_td: np.ndarray, vel_td: np.ndarray, target_td2: np.ndarray,
                    flight_time: float, z_coeffs: np.ndarray, nodes: CmpNodes,
                    z_floor: float, gravity: float) -> HorizontalPlan:
    """Plan x(t_s), y(t_s) of one stance, eqs. (18)-(27); see :func:`focus_horizontal`."""
    coeffs, cmp_mean, cmp_rms = focus_horizontal(pos_td, vel_td, target_td2, flight_time,
                                                 z_coeffs, nodes, z_floor)
    return HorizontalPlan(np.array(coeffs), np.array(cmp_mean), np.array(cmp_rms))


def focus_horizontal(pos_td, vel_td, target_td2, flight_time: float, z_coeffs,
                     nodes: CmpNodes, z_floor: float) -> tuple[list, list, list]:
    """Plan x(t_s), y(t_s) of one stance, eqs. (18)-(27).

    ``pos_td``, ``vel_td``: horizontal CoM touch-down state (2,) [m], [m/s];
    ``target_td2``: desired CoM position (2,) at the next touch-down [m];
    ``flight_time``: T_f of the flight after this stance [s]; ``z_coeffs``: the six coefficients
    of the vertical plan.  Returns the coefficient rows of x and y, the mean CMP and its RMS
    deviation, as plain floats (:func:`focus_with` the :func:`focus_moments` of the vertical
    plan).
    """
    return focus_with(focus_moments(z_coeffs, flight_time, nodes, z_floor),
                      float(pos_td[0]), float(pos_td[1]), float(vel_td[0]), float(vel_td[1]),
                      float(target_td2[0]), float(target_td2[1]))


class FocusMoments(NamedTuple):
    """What the focusing (21)-(27) of a stance needs of its vertical plan and flight time T_f
    (:func:`focus_moments`): the same for x and y and for every horizontal touch-down state.

    ``stance_time`` T_s and ``t_cycle`` = T_s + T_f [s]; ``alpha4`` and ``d`` = alpha5 / alpha4
    of (18) in (p4, p5); ``k_rr``: alpha of (25); the covariances ``k_ta``, ``k_tb``, ``k_ab``,
    ``k_aa`` (23) of t_s and the CMP quintics A, B over the nodes and their means ``mean_a``,
    ``mean_b``; ``t_mean`` and ``t_var``: mean and variance of t_s over the nodes; the
    products of them that :func:`focus_with` uses for each stance: ``beta_p1`` and ``beta_c``,
    beta / 2 of (25) per unit chidot_TD and per unit c, and ``p3_p4`` = -2 T_s, ``p3_p5`` =
    10/3 T_s^2 of p3 = p3_p4 p4 - p3_p5 p5.
    """

    stance_time: float
    t_cycle: float
    alpha4: float
    d: float
    k_rr: float
    k_ta: float
    k_tb: float
    k_ab: float
    k_aa: float
    mean_a: float
    mean_b: float
    t_mean: float
    t_var: float
    beta_p1: float
    beta_c: float
    p3_p4: float
    p3_p5: float


def focus_moments(z_coeffs, flight_time: float, nodes: CmpNodes,
                  z_floor: float) -> FocusMoments:
    """The part of the focusing (18)-(27) that depends on the vertical plan ``z_coeffs`` (its
    six coefficients), the flight time T_f [s] after the stance and the ground ``z_floor`` [m]
    only (:class:`FocusMoments`).

    The first three BCs of (19) fix p0 = chi_TD, p1 = chidot_TD, p2 = 0, and chiddot(T_s) = 0
    gives p3 = -2 T_s p4 - (10/3) T_s^2 p5.  The stance is then parameterised by (p4, p5): the
    next-touch-down condition (18) reads alpha4 p4 + alpha5 p5 = rhs, and the CMP (21) is
    chi_TD + chidot_TD t_s + p4 A(t_s) + p5 B(t_s) with quintics A, B that depend on the vertical
    plan only.  Eliminating p4 leaves the one free parameter of (20) (p5 here, a rescaling of
    p~_chi), and the minimum of the quadratic (25) is taken in closed form (27).
    """
    T, Tf = nodes.stance_time, flight_time
    # f_chi / f_z = (12 p4 + 20 p5 (t_s + T_s)) / (12 p4_z) for planned stances (both accelerations
    # carry t_s (t_s - T_s)), so (21) is chi - zeta (12 p4 + 20 p5 (t_s + T_s)) with the quartic
    # zeta = (z - z_floor) / (12 p4_z)
    p0z, p1z, p2z, p3z, p4z = map(float, z_coeffs[:5])
    k = 1.0 / (12.0 * p4z)
    z0, z1, z2, z3, z4 = (p0z - z_floor) * k, p1z * k, p2z * k, p3z * k, p4z * k
    cmp_a = (-12.0 * z0, -12.0 * z1, -12.0 * z2, -2.0 * T - 12.0 * z3, 1.0 - 12.0 * z4, 0.0)
    cmp_b = (-20.0 * T * z0, -20.0 * (T * z1 + z0), -20.0 * (T * z2 + z1),
             -10.0 / 3.0 * T * T - 20.0 * (T * z3 + z2), -20.0 * (T * z4 + z3), 1.0 - 20.0 * z4)
    # discretised means and mean squares (22), (25): sums over the Gauss nodes, written with the
    # node moment matrix H = sum_k w_k t(t_k) t(t_k)^T (row 0: means, row 1: products with t_s);
    # ndarray.dot: the same BLAS products as np.dot and the @ operator, with less call overhead
    basis = np.array((cmp_a, cmp_b))
    moments = basis.dot(nodes.moments)  # (2, 6)
    (aa, ab), (_, bb) = moments.dot(basis.T).tolist()
    (mean_a, t_a, *_), (mean_b, t_b, *_) = moments.tolist()
    t_mean = nodes.t_mean
    # covariances k^T of (23) between t_s, A and B
    k_aa, k_ab, k_bb = aa - mean_a * mean_a, ab - mean_a * mean_b, bb - mean_b * mean_b
    k_ta, k_tb = t_a - t_mean * mean_a, t_b - t_mean * mean_b

    alpha4 = -T**3 * (T + 2.0 * Tf)  # (18) on p4 after substituting p3
    alpha5 = -T**4 * (7.0 / 3.0 * T + 5.0 * Tf)  # (18) on p5
    d = alpha5 / alpha4  # p4 = c - d p5 on the constraint
    k_rr = k_bb - 2.0 * d * k_ab + d * d * k_aa  # alpha of (25): spread along the free direction
    return _new(FocusMoments, (  # FocusMoments(...), faster
        T, T + Tf, alpha4, d, k_rr, k_ta, k_tb, k_ab, k_aa, mean_a, mean_b, t_mean, nodes.t_var,
        k_tb - d * k_ta, k_ab - d * k_aa, -2.0 * T, 10.0 / 3.0 * T * T))


def focus_with(m: FocusMoments, x_td: float, y_td: float, xdot_td: float, ydot_td: float,
               x_target: float, y_target: float) -> tuple[tuple, tuple, tuple]:
    """The focused x(t_s), y(t_s) (20), (27) of a stance with the vertical part ``m``
    (:func:`focus_moments`) from the horizontal touch-down state (``x_td``, ``y_td`` [m],
    ``xdot_td``, ``ydot_td`` [m/s]) towards the next touch-down target (``x_target``,
    ``y_target`` [m], (18)): the coefficient rows of x and y, the mean CMP and its RMS
    deviation, as tuples of plain floats."""
    (_, t_cycle, alpha4, d, k_rr, k_ta, _, _, k_aa, mean_a, mean_b, t_mean, tt, beta_p1, beta_c,
     p3_p4, p3_p5) = m  # beta_p1, beta_c: the same for x and y
    sqrt = math.sqrt
    # x, then y: the same operations for both axes
    c = (x_target - x_td - xdot_td * t_cycle) / alpha4
    beta_half = xdot_td * beta_p1 + c * beta_c  # beta / 2 of (25)
    x5 = -beta_half / k_rr if k_rr > 0.0 else 0.0  # (27)
    x4 = c - d * x5
    gamma = xdot_td * xdot_td * tt + 2.0 * xdot_td * c * k_ta + c * c * k_aa  # gamma of (25)
    x_rms = gamma + x5 * beta_half
    x_rms = sqrt(0.0 if x_rms < 0.0 else x_rms)  # sqrt(max(., 0.0)), without the call
    c = (y_target - y_td - ydot_td * t_cycle) / alpha4
    beta_half = ydot_td * beta_p1 + c * beta_c
    y5 = -beta_half / k_rr if k_rr > 0.0 else 0.0
    y4 = c - d * y5
    gamma = ydot_td * ydot_td * tt + 2.0 * ydot_td * c * k_ta + c * c * k_aa
    y_rms = gamma + y5 * beta_half
    y_rms = sqrt(0.0 if y_rms < 0.0 else y_rms)
    # (20), with p3 = -2 T_s p4 - 10/3 T_s^2 p5; the mean CMP (22)
    return (((x_td, xdot_td, 0.0, p3_p4 * x4 - p3_p5 * x5, x4, x5),
             (y_td, ydot_td, 0.0, p3_p4 * y4 - p3_p5 * y5, y4, y5)),
            (x_td + xdot_td * t_mean + x4 * mean_a + x5 * mean_b,
             y_td + ydot_td * t_mean + y4 * mean_a + y5 * mean_b),
            (x_rms, y_rms))


def cmp_trajectory(coeffs_xyz: np.ndarray, times: np.ndarray, stance_time: float,
                   z_floor: float) -> np.ndarray:
    """CMP chi_int(t_s) (21) of a planned stance at ``times`` (n,) -> (n, 2) [m].

    Uses the analytic limit of f_chi / f_z at the stance ends (both vanish there): for planned
    stances both accelerations share the factor t_s (t_s - T_s), so the ratio is
    (12 p4_chi + 20 p5_chi (t_s + T_s)) / (12 p4_z), valid on the closed interval [0, T_s].
    """
    times = np.asarray(times, dtype=float)
    pos = position_rows(times) @ coeffs_xyz.T  # (n, 3)
    p4z = coeffs_xyz[2, 4]
    ratio = (12.0 * coeffs_xyz[:2, 4][None, :]
             + 20.0 * coeffs_xyz[:2, 5][None, :] * (times[:, None] + stance_time)) / (12.0 * p4z)
    return pos[:, :2] - ratio * (pos[:, 2:3] - z_floor)
