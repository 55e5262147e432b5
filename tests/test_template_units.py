"""The template's formulas against independent formulations of the paper's equations."""
from __future__ import annotations

import math

import numpy as np
import pytest

from bid_wbc.errors import NoPlanError
from bid_wbc.template import (CmpNodes, Joystick, cmp_trajectory, plan_horizontal, plan_vertical,
                              predict_touchdown, touchdown_height)
from bid_wbc.template.polynomials import acceleration_row, position_row, velocity_row

G = 9.81
T_S = 0.15
Z_APEX = 1.1


def rows(t, n=6):
    return position_row(t)[:n], velocity_row(t)[:n], acceleration_row(t)[:n]


def paper_vertical(z_td, zdot_td):
    """(8)-(16) literally: pseudo-inverse (10), null space (11), roots of (16)."""
    p0r, v0r, a0r = rows(0.0, 5)
    pTr, vTr, aTr = rows(T_S, 5)
    B = np.vstack((p0r, v0r, a0r, aTr))
    b = np.array([z_td, zdot_td, -G, -G])
    p_z0 = B.T @ np.linalg.solve(B @ B.T, b)  # (10)
    r_z = np.append(-np.linalg.solve(B[:, :4], B[:, 4]), 1.0)  # (11)
    a = (vTr @ r_z) ** 2 / (2 * G)
    bq = pTr @ r_z + (vTr @ p_z0) * (vTr @ r_z) / G
    c = pTr @ p_z0 + (vTr @ p_z0) ** 2 / (2 * G) - Z_APEX  # (16)
    candidates = [np.real(x) for x in np.roots([a, bq, c]) if abs(np.imag(x)) < 1e-12]
    solutions = [p_z0 + r_z * x for x in candidates]
    solutions = [p for p in solutions if vTr @ p > 0]  # positive take-off velocity
    assert len(solutions) == 1
    return solutions[0]


@pytest.mark.parametrize("z_td,zdot_td", [(1.0, -1.4), (0.97, -2.5), (1.02, -0.3), (0.6, -4.0)])
def test_vertical_plan_equals_paper_formulation(z_td, zdot_td):
    plan = plan_vertical(z_td, zdot_td, T_S, Z_APEX, G)
    np.testing.assert_allclose(plan.coeffs[:5], paper_vertical(z_td, zdot_td), rtol=1e-9, atol=1e-9)
    assert plan.coeffs[5] == 0.0


def test_vertical_plan_integrates_to_the_apex():
    """Integrate the planned acceleration numerically and fly ballistically to the apex."""
    plan = plan_vertical(1.0, -1.4, T_S, Z_APEX, G)
    n = 20000
    h = T_S / n
    z, zdot = 1.0, -1.4
    for i in range(n):  # midpoint rule on the acceleration polynomial
        acc = plan.coeffs @ acceleration_row((i + 0.5) * h)
        z += zdot * h + 0.5 * acc * h * h
        zdot += acc * h
    assert abs(z - plan.z_takeoff) < 1e-7 and abs(zdot - plan.zdot_takeoff) < 1e-7
    assert zdot > 0
    assert abs(z + zdot**2 / (2 * G) - Z_APEX) < 1e-7
    # zero vertical leg force at both stance ends (8): zddot = -g
    for t in (0.0, T_S):
        assert abs(plan.coeffs @ acceleration_row(t) + G) < 1e-9


def test_vertical_plan_reports_unreachable_apex():
    with pytest.raises(NoPlanError, match="unreachable"):
        plan_vertical(1.5, 0.5, T_S, Z_APEX, G)


def test_touchdown_prediction_matches_integrated_flight():
    pos, vel = np.array([0.3, -0.2, 1.05]), np.array([2.0, 0.4, 0.9])
    pred = predict_touchdown(pos, vel, 0.0, 1.0, 0.05, G)
    # integrate the flight with small steps until z < z_TD while descending
    h = 1e-6
    p, v, t = pos.copy(), vel.copy(), 0.0
    while not (p[2] < 1.0 and v[2] < 0):
        p += v * h + np.array([0, 0, -0.5 * G * h * h])
        v[2] -= G * h
        t += h
    assert abs(t - pred.dt_touchdown) < 2e-6
    np.testing.assert_allclose(pred.pos, p, atol=1e-5)
    np.testing.assert_allclose(pred.vel, v, atol=1e-5)


def test_touchdown_height_clamp_keeps_the_root_real():
    # a low flight: apex 0.9 m above the floor, below Delta z_TD,des = 1.0 m
    z, zdot = 0.85, math.sqrt(2 * G * 0.05)
    dz = touchdown_height(z, zdot, 0.0, 1.0, 0.05, G)
    assert abs(dz - (0.9 - 0.05)) < 1e-12
    pred = predict_touchdown(np.array([0, 0, z]), np.array([0, 0, zdot]), 0.0, 1.0, 0.05, G)
    assert math.isfinite(pred.dt_touchdown) and pred.dt_touchdown > 0
    assert abs(pred.pos[2] - dz) < 1e-12


def paper_horizontal_p0_r(chi_td, chidot_td, target, t_f):
    """(19) literally, with the pseudo-inverse (10) and null space (11)."""
    p0r, v0r, a0r = rows(0.0)
    pTr, vTr, aTr = rows(T_S)
    B = np.vstack((p0r, v0r, a0r, aTr, pTr + t_f * vTr))
    b = np.array([chi_td, chidot_td, 0.0, 0.0, target])
    p0 = B.T @ np.linalg.solve(B @ B.T, b)
    r = np.append(-np.linalg.solve(B[:, :5], B[:, 5]), 1.0)
    return B, b, p0, r


def dense_cmp(p_chi, p_z, n=4000):
    """CMP (21) at n midpoints with the generic force ratio, and its mean (22)."""
    ts = (np.arange(n) + 0.5) * T_S / n
    out = []
    for t in ts:
        z = p_z @ position_row(t)
        ratio = (p_chi @ acceleration_row(t)) / (p_z @ acceleration_row(t) + G)
        out.append(p_chi @ position_row(t) - ratio * z)
    return np.array(out)


def test_horizontal_plan_equals_paper_three_sample_focusing():
    """(19)-(27) literally: p_chi = p0 + r p~, three samples of the discretised cost (26)-(27)."""
    z_plan = plan_vertical(0.99, -1.45, T_S, Z_APEX, G)
    chi_td, chidot_td, target, t_f = 0.12, 1.8, 1.12, 0.31
    B, b, p0, r = paper_horizontal_p0_r(chi_td, chidot_td, target, t_f)
    eps = {}
    for s in (-1.0, 0.0, 1.0):
        cmp = dense_cmp(p0 + s * r, z_plan.coeffs)
        eps[s] = np.mean((cmp - cmp.mean()) ** 2)  # (22)-(25) as sums
    p_star = (eps[-1] - eps[1]) / (2 * (eps[-1] + eps[1] - 2 * eps[0]))  # (27)
    p_paper = p0 + p_star * r
    plan = plan_horizontal(np.array([chi_td, 0.0]), np.array([chidot_td, 0.0]),
                           np.array([target, 0.0]), t_f, z_plan.coeffs, CmpNodes(T_S, 16), 0.0, G)
    np.testing.assert_allclose(B @ plan.coeffs[0], b, atol=1e-9)  # all five BCs hold
    # same trajectory (dense midpoint sums differ from the exact integrals by O(1/n^2))
    ts = np.linspace(0, T_S, 50)
    traj_paper = np.array([p_paper @ position_row(t) for t in ts])
    traj_ours = np.array([plan.coeffs[0] @ position_row(t) for t in ts])
    assert np.max(np.abs(traj_paper - traj_ours)) < 1e-7
    assert abs(dense_cmp(p_paper, z_plan.coeffs).mean() - plan.cmp_mean[0]) < 1e-6


def test_focusing_is_the_minimum_of_the_cmp_spread():
    z_plan = plan_vertical(1.0, -1.4, T_S, Z_APEX, G)
    nodes = CmpNodes(T_S, 16)
    plan = plan_horizontal(np.array([0.0, 0.06]), np.array([2.0, -0.3]), np.array([1.2, -0.06]),
                           0.3, z_plan.coeffs, nodes, 0.0, G)
    _, _, _, r = paper_horizontal_p0_r(0.0, 2.0, 1.2, 0.3)
    spread = lambda p: np.std(dense_cmp(p, z_plan.coeffs, 2000))  # noqa: E731
    best = spread(plan.coeffs[0])
    assert abs(best - plan.cmp_rms[0]) < 1e-6
    for delta in (-1e-1, -1e-2, 1e-2, 1e-1):
        assert spread(plan.coeffs[0] + delta * r / np.linalg.norm(r)) > best


def test_cmp_trajectory_has_finite_limits_at_the_stance_ends():
    z_plan = plan_vertical(1.0, -1.4, T_S, Z_APEX, G)
    plan = plan_horizontal(np.zeros(2), np.array([2.0, 0.2]), np.array([1.1, 0.1]), 0.3,
                           z_plan.coeffs, CmpNodes(T_S, 16), 0.0, G)
    coeffs = np.vstack((plan.coeffs, z_plan.coeffs))
    ends = cmp_trajectory(coeffs, np.array([0.0, T_S]), T_S, 0.0)
    near = cmp_trajectory(coeffs, np.array([1e-7, T_S - 1e-7]), T_S, 0.0)
    assert np.all(np.isfinite(ends))
    np.testing.assert_allclose(ends, near, atol=1e-6)
    # and it equals the generic ratio (21) in the interior
    t = 0.05
    generic = (plan.coeffs[0] @ position_row(t)
               - (plan.coeffs[0] @ acceleration_row(t)) / (z_plan.coeffs @ acceleration_row(t) + G)
               * (z_plan.coeffs @ position_row(t)))
    assert abs(cmp_trajectory(coeffs, np.array([t]), T_S, 0.0)[0, 0] - generic) < 1e-12


@pytest.mark.parametrize("n", [6, 16, 40])
def test_node_count_doubling_moves_the_foot_target_less_than_0_1_mm(n):
    z_plan = plan_vertical(0.995, -1.5, T_S, Z_APEX, G)
    args = (np.array([0.2, 0.1]), np.array([2.5, -0.4]), np.array([1.5, -0.05]), 0.29,
            z_plan.coeffs)
    a = plan_horizontal(*args, CmpNodes(T_S, n), 0.0, G)
    b = plan_horizontal(*args, CmpNodes(T_S, 2 * n), 0.0, G)
    assert np.max(np.abs(a.cmp_mean - b.cmp_mean)) < 1e-4


def test_joystick_extrapolation_follows_the_integrated_arc():
    joy = Joystick(pos=[1.0, -2.0], yaw=0.3)
    joy.command([1.5, 0.2], 0.5)
    pos, yaw = joy.predict(2.0)
    for _ in range(20000):  # forward Euler on the heading-frame velocity with tiny steps
        c, s = math.cos(joy.yaw), math.sin(joy.yaw)
        joy.pos += 1e-4 * np.array([c * 1.5 - s * 0.2, s * 1.5 + c * 0.2])
        joy.yaw += 0.5 * 1e-4
    np.testing.assert_allclose(pos, joy.pos, atol=1e-4)
    assert abs(yaw - joy.yaw) < 1e-9
    # sway: left touch-down offset to the heading's left
    target = Joystick(pos=[0, 0], yaw=0.5).touchdown_target(0.0, 0, 0.06)
    np.testing.assert_allclose(target, 0.06 * np.array([-math.sin(0.5), math.cos(0.5)]))


def test_the_point_mass_loops_shortcuts_keep_the_plain_numbers():
    """The point-mass loop's shortcuts keep the numbers of the plain computation: a
    stance planned with the flat floor's kept vertical parts (:class:`VerticalMemo`, asked twice
    so that the second answer comes from the memo) equals the one planned without, field by
    field; the tick-mean acceleration equals the plan's velocity rows differenced; the swing's
    float path equals :func:`swing_state`."""
    from bid_wbc.config import load_controller
    from bid_wbc.template.stance import VerticalMemo, plan_stance
    from bid_wbc.template.swing import swing_values

    def spline(lift, land, t, t_lift=0.1, t_land=0.4, height=0.15):
        s = min(max((t - t_lift) / (t_land - t_lift), 0.0), 1.0)  # resting outside the swing
        blend = s**3 * (10 - 15 * s + 6 * s**2)
        return lift + (land - lift) * blend + np.array([0, 0, height * 16 * s**2 * (1 - s)**2])

    params = load_controller("paper").template
    nodes = CmpNodes(params.stance_time, params.cmp_nodes)
    memo = VerticalMemo(params, nodes)
    rng = np.random.default_rng(5)

    def target(t_td, leg):
        return np.array([0.3 + 1.7 * t_td, 0.06 if leg == 0 else -0.06])

    for _ in range(40):
        pos = np.array([rng.uniform(-1, 1), rng.uniform(-0.2, 0.2), rng.uniform(0.98, 1.02)])
        vel = np.array([rng.uniform(-3, 3), rng.uniform(-0.5, 0.5), rng.uniform(-1.6, -1.2)])
        plain = plan_stance(params, nodes, 0, 0.25, pos, vel, target)
        for _ in range(2):
            kept = plan_stance(params, nodes, 0, 0.25, pos, vel, target, memo=memo)
            for a, b in zip(plain, kept):
                assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
        for t0 in (0.0, 0.0371, params.stance_time - 1e-3):
            t1 = min(t0 + 1e-3, params.stance_time)
            direct = plain.coeffs @ (velocity_row(t1) - velocity_row(t0)) / 1e-3
            assert plain.mean_com_acceleration(t0, t1, 1e-3).tobytes() == direct.tobytes()
        lift, land = plain.foot + np.array([-0.5, 0.1, 0.0]), plain.foot
        for t in (0.1, 0.2, 0.3, 0.45):
            p, v, a = swing_values(lift, land, 0.1, 0.4, t, 0.15)
            assert np.allclose(p, spline(lift, land, t), atol=1e-12)
            if v is None:  # resting before lift-off and after landing
                assert t <= 0.1 or t >= 0.4
                continue
            h = 1e-5  # central differences of the independent spline
            assert np.allclose(v, (spline(lift, land, t + h) - spline(lift, land, t - h)) / (2 * h),
                               atol=1e-6)
            assert np.allclose(a, (spline(lift, land, t + h) - 2 * spline(lift, land, t)
                                   + spline(lift, land, t - h)) / h**2, atol=2e-3)
    assert 0 < len(memo._kept) <= 40
