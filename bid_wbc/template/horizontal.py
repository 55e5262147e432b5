"""Horizontal stance planning with force focusing, paper eqs. (18)-(27).

For chi in {x, y} the quintic chi(t_s) = t_chi^T(t_s) p_chi meets the five linear boundary
conditions (19): chi(0) = chi_TD, chidot(0) = chidot_TD, chiddot(0) = 0, chiddot(T_s) = 0 and
the CoM position at the next touch-down chi(T_s) + T_f chidot(T_s) = chi_TD,2,des (18).  The
remaining free parameter p~_chi of (20) is chosen to minimise the mean square deviation (25) of
the leg-force ground intersection point (CMP, (21)) from its mean (22).

Implementation notes (DESIGN pitfalls 1 and 2):

* d(t_s) of (21) depends on the vertical plan only, so the cost (25) is exactly quadratic in
  p~_chi and its minimiser -beta / (2 alpha) of (27) is computed directly from the discretised
  alpha and beta (the paper's three samples (26) give the same numbers).
* The integrals (22) and (25) become weighted sums over n Gauss-Legendre nodes inside (0, T_s)
  (``template.cmp_nodes``).  For a planned stance f_chi / f_z is linear in t_s (both
  accelerations carry the factor t_s (t_s - T_s)), so chi_int(t_s) is a quintic whose value at
  t_s = 0 and T_s is the analytic limit of the 0/0 in (21).  The sums are therefore computed as
  quadratic forms phi^T H phi with the node moment matrix H = sum_k w_k t(t_k) t(t_k)^T
  precomputed once: the same numbers as evaluating (21) node by node, at a fraction of the cost;
  from n = 6 nodes on they equal the exact integrals.
* Any particular solution and any scaling of the null-space vector give the same optimum; we
  use the minimum-norm particular solution of the reduced 2x3 system, which equals (10)
  restricted to [p3, p4, p5], and its cross-product null vector (equivalent to (11)).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .polynomials import acceleration_rows, position_rows, velocity_rows


class CmpNodes:
    """Gauss-Legendre evaluation nodes of the focusing cost on (0, T_s), built once per T_s."""

    def __init__(self, stance_time: float, n_nodes: int):
        x, w = np.polynomial.legendre.leggauss(n_nodes)
        self.stance_time = stance_time
        self.times = 0.5 * stance_time * (x + 1.0)  # t_s,eval [s]
        self.weights = 0.5 * w  # normalised: sum = 1, so sums are (1/T_s) * integrals
        self.pos_rows = position_rows(self.times)  # (n, 6)
        self.acc_rows = acceleration_rows(self.times)  # (n, 6)
        self.stacked_rows = np.vstack((self.pos_rows, self.acc_rows))
        # rows of (19) on [p3, p4, p5] that depend on T_s only: t_chiddot(T_s) and the position
        # and velocity rows at T_s (the (18) row is position + T_f velocity)
        T = stance_time
        self.end_acc_tail = (6.0 * T, 12.0 * T**2, 20.0 * T**3)
        self.end_acc_tail_norm2 = sum(a * a for a in self.end_acc_tail)
        self.end_pos_vel_tail = ((T**3, 3.0 * T**2), (T**4, 4.0 * T**3), (T**5, 5.0 * T**4))
        # columns t^T(T_s) and t_dot^T(T_s): take-off position and velocity of a plan
        self.end_rows = np.column_stack((position_rows([stance_time])[0],
                                         velocity_rows([stance_time])[0]))
        # d(t_s)^T of (21) acts on p0 and p1 as [1, t_s] (no acceleration part): the p0 part of
        # the CMP is constant and the p1 part is t_s, whose mean and deviation are fixed.
        self.n = n_nodes
        self.pos_tail = np.ascontiguousarray(self.pos_rows[:, 3:])
        self.acc_tail = np.ascontiguousarray(self.acc_rows[:, 3:])
        # node moments H[i, j] = sum_k w_k t_k^(i + j): sums over the nodes of products of two
        # quintics a(t), b(t) are a^T H b (exact integrals / T_s for n >= 6 Gauss nodes)
        self.moments = self.pos_rows.T @ (self.pos_rows * self.weights[:, None])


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


def focus_horizontal(pos_td, vel_td, target_td2, flight_time: float, z_coeffs: np.ndarray,
                     nodes: CmpNodes, z_floor: float) -> tuple[list, list, list]:
    """Plan x(t_s), y(t_s) of one stance, eqs. (18)-(27).

    ``pos_td``, ``vel_td``: horizontal CoM touch-down state (2,) [m], [m/s];
    ``target_td2``: desired CoM position (2,) at the next touch-down [m];
    ``flight_time``: T_f of the flight after this stance [s]; ``z_coeffs`` (6,): vertical plan.
    Returns the coefficient rows of x and y, the mean CMP and its RMS deviation as plain floats.

    With p0, p1 fixed and p2 = 0, p_chi = [chi_TD, chidot_TD, 0, rhs_chi u + p~_chi r] where u is
    the minimum-norm solution of the reduced system (19) for right-hand side [0, 1] and r its
    null vector; the CMP (21) is then chi_TD + chidot_TD t_s + rhs_chi d_u(t_s) + p~ d_r(t_s).
    """
    T, Tf = nodes.stance_time, flight_time
    # reduced system (19) on [p3, p4, p5]: rows a0 (chiddot(T_s) = 0) and a1 ((18)), in scalars
    a00, a01, a02 = nodes.end_acc_tail
    (b0, c0), (b1, c1), (b2, c2) = nodes.end_pos_vel_tail
    a10, a11, a12 = b0 + Tf * c0, b1 + Tf * c1, b2 + Tf * c2
    g00 = nodes.end_acc_tail_norm2
    g01 = a00 * a10 + a01 * a11 + a02 * a12
    g11 = a10 * a10 + a11 * a11 + a12 * a12
    det = g00 * g11 - g01 * g01
    u0, u1, u2 = ((a10 * g00 - a00 * g01) / det, (a11 * g00 - a01 * g01) / det,
                  (a12 * g00 - a02 * g01) / det)  # (10) restricted to [p3, p4, p5]
    n0, n1, n2 = a01 * a12 - a02 * a11, a02 * a10 - a00 * a12, a00 * a11 - a01 * a10  # a0 x a1
    norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / norm, n1 / norm, n2 / norm  # r_chi of (11), unit length

    # right-hand side of (18) after moving the fixed coefficients p0 = chi_TD, p1 = chidot_TD over
    px, py, vx, vy = float(pos_td[0]), float(pos_td[1]), float(vel_td[0]), float(vel_td[1])
    rx = float(target_td2[0]) - px - vx * (T + Tf)
    ry = float(target_td2[1]) - py - vy * (T + Tf)

    # CMP basis functions (21) as polynomials in t_s: for a planned stance the lever
    # (z - z_floor) / (zddot + g) times t_chiddot^T p equals zeta(t_s) (12 p4 + 20 p5 (t_s + T_s))
    # with zeta = (z - z_floor) / (12 p4_z) (both accelerations share the factor t_s (t_s - T_s)).
    # Columns: the CMP of p3, p4, p5 (phi3, phi4, phi5), of p0 (1) and of p1 (t_s).
    p0z, p1z, p2z, p3z, p4z = (float(c) for c in z_coeffs[:5])
    k = 1.0 / (12.0 * p4z)
    z0, z1, z2, z3, z4 = (p0z - z_floor) * k, p1z * k, p2z * k, p3z * k, p4z * k
    c5 = 20.0 * T
    phi = np.array([
        [0.0, -12.0 * z0, -c5 * z0, 1.0, 0.0],
        [0.0, -12.0 * z1, -c5 * z1 - 20.0 * z0, 0.0, 1.0],
        [0.0, -12.0 * z2, -c5 * z2 - 20.0 * z1, 0.0, 0.0],
        [1.0, -12.0 * z3, -c5 * z3 - 20.0 * z2, 0.0, 0.0],
        [0.0, 1.0 - 12.0 * z4, -c5 * z4 - 20.0 * z3, 0.0, 0.0],
        [0.0, 0.0, 1.0 - 20.0 * z4, 0.0, 0.0],
    ])
    # discretised means and mean squares (22), (25): sums over the nodes of the weighted products,
    # precomputed as the node moment matrix H = V^T W V of the monomials
    G = (phi.T @ (nodes.moments @ phi)).tolist()
    m = G[3][:3]  # e^T of (22) on [p3, p4, p5]
    t_mean = G[3][4]
    u = (u0, u1, u2)
    r = (n0, n1, n2)
    mean_u = m[0] * u0 + m[1] * u1 + m[2] * u2
    mean_r = m[0] * n0 + m[1] * n1 + m[2] * n2
    # M of (25) on the deviations k^T of (23): covariances of d_u, d_r and t_s
    uu = ur = rr = 0.0
    for i in range(3):
        row = G[i]
        cu = row[0] * u0 + row[1] * u1 + row[2] * u2 - m[i] * mean_u
        cr = row[0] * n0 + row[1] * n1 + row[2] * n2 - m[i] * mean_r
        uu += u[i] * cu
        ur += u[i] * cr
        rr += r[i] * cr
    trow = G[4]
    tu = trow[0] * u0 + trow[1] * u1 + trow[2] * u2 - t_mean * mean_u
    tr = trow[0] * n0 + trow[1] * n1 + trow[2] * n2 - t_mean * mean_r
    tt = trow[4] - t_mean * t_mean

    coeffs, cmp_mean, cmp_rms = [], [], []  # plain floats: the caller assembles arrays once
    for p0, p1, rhs in ((px, vx, rx), (py, vy, ry)):
        # (25): alpha = <r, r>, beta = 2 <p_0, r>, gamma = <p_0, p_0> on the CMP deviations
        beta_half = p1 * tr + rhs * ur
        p_tilde = -beta_half / rr if rr > 0.0 else 0.0  # (27)
        gamma = p1 * p1 * tt + rhs * rhs * uu + 2.0 * p1 * rhs * tu
        cmp_ms = gamma + 2.0 * beta_half * p_tilde + rr * p_tilde * p_tilde
        coeffs.append([p0, p1, 0.0, rhs * u0 + p_tilde * n0, rhs * u1 + p_tilde * n1,
                       rhs * u2 + p_tilde * n2])  # (20)
        cmp_mean.append(p0 + p1 * t_mean + rhs * mean_u + p_tilde * mean_r)
        cmp_rms.append(math.sqrt(max(cmp_ms, 0.0)))
    return coeffs, cmp_mean, cmp_rms


def cmp_trajectory(coeffs_xyz: np.ndarray, times: np.ndarray, stance_time: float,
                   z_floor: float) -> np.ndarray:
    """CMP chi_int(t_s) (21) of a planned stance at ``times`` (n,) -> (n, 2) [m].

    Uses the analytic limit of f_chi / f_z at the stance ends (DESIGN pitfall 1): for planned
    stances both accelerations share the factor t_s (t_s - T_s), so the ratio is
    (12 p4_chi + 20 p5_chi (t_s + T_s)) / (12 p4_z), valid on the closed interval [0, T_s].
    """
    times = np.asarray(times, dtype=float)
    pos = position_rows(times) @ coeffs_xyz.T  # (n, 3)
    p4z = coeffs_xyz[2, 4]
    ratio = (12.0 * coeffs_xyz[:2, 4][None, :]
             + 20.0 * coeffs_xyz[:2, 5][None, :] * (times[:, None] + stance_time)) / (12.0 * p4z)
    return pos[:, :2] - ratio * (pos[:, 2:3] - z_floor)
