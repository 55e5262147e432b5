"""The leg's reach and the path that follows a pushed CoM (bid_wbc.template.reach,
Joystick.follow / absorb), checked against geometry computed here."""
from __future__ import annotations

import math

import numpy as np

from bid_wbc.config import TemplateParams
from bid_wbc.template.horizontal import CmpNodes
from bid_wbc.template.reach import FootReach
from bid_wbc.template.stance import plan_stance
from bid_wbc.template.steering import LEFT, RIGHT, Joystick

REACH = FootReach(forward=0.4, inward=0.02, outward=0.35)


def heading_frame(point, origin, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(point) - np.asarray(origin)
    return np.array((c * d[0] + s * d[1], -s * d[0] + c * d[1]))


def test_a_reachable_cmp_is_kept_and_an_unreachable_one_goes_to_the_edge():
    yaw, pos, vel = 0.7, np.array([1.0, 2.0, 1.0]), np.array([2.0 * math.cos(0.7),
                                                              2.0 * math.sin(0.7), -1.0])
    foothold = REACH.foothold(LEFT, pos, vel, yaw, 0.15)
    c, s = math.cos(yaw), math.sin(yaw)
    inside = pos[:2] + 0.2 * np.array((c, s)) + 0.1 * np.array((-s, c))
    assert np.allclose(foothold(inside), inside, atol=0, rtol=0)
    # 0.6 m ahead and 0.5 m out to the left: clamped to 0.4 ahead, 0.35 out of the stance's
    # middle (the CoM moves 0.3 m along the heading in the stance, none across)
    far = pos[:2] + 0.6 * np.array((c, s)) + 0.5 * np.array((-s, c))
    local = heading_frame(foothold(far), pos[:2], yaw)
    assert np.allclose(local, (0.4, 0.35), atol=1e-12)
    # a left foot may cross at most 2 cm to the right; a right one 0.35 m to the right
    across = pos[:2] + 0.1 * np.array((c, s)) - 0.3 * np.array((-s, c))
    assert np.allclose(heading_frame(foothold(across), pos[:2], yaw), (0.1, -0.02), atol=1e-12)
    right = REACH.foothold(RIGHT, pos, vel, yaw, 0.15)
    assert np.allclose(right(across), across, atol=1e-12)
    # behind the take-off CoM by more than 0.4 m
    behind = pos[:2] - 0.2 * np.array((c, s))
    assert np.allclose(heading_frame(foothold(behind), pos[:2], yaw), (2.0 * 0.15 - 0.4, 0.0),
                       atol=1e-12)


def test_the_stance_puts_its_mean_cmp_on_the_foothold():
    """plan_stance's foothold: the mean CMP (22) of the plan, recomputed here from its
    polynomials, lies on the clamped point, and the next touch-down target moved for it."""
    params = TemplateParams()
    nodes = CmpNodes(params.stance_time, params.cmp_nodes)
    pos, vel = np.array([0.0, 0.0, 1.0]), np.array([2.0, 0.8, -1.2])

    def target(t_td, leg):  # far back on the left: the free plan's CMP is out of reach
        return np.array([0.2, -0.6])

    free = plan_stance(params, nodes, RIGHT, 0.0, pos, vel, target)
    foothold = REACH.foothold(RIGHT, pos, vel, 0.0, params.stance_time)
    goal = np.array(foothold(free.foot[:2]))
    assert np.linalg.norm(goal - free.foot[:2]) > 0.05
    held = plan_stance(params, nodes, RIGHT, 0.0, pos, vel, target, foothold=foothold)
    n = 20000  # the time mean (22) of the CMP (21) by the midpoint rule (the ends are 0/0)
    t = (np.arange(n) + 0.5) * params.stance_time / n
    rows = np.vstack([t ** k for k in range(6)])
    acc_rows = np.vstack([k * (k - 1) * t ** max(k - 2, 0) for k in range(6)])
    com, acc = held.coeffs @ rows, held.coeffs @ acc_rows
    mean = (com[:2] - com[2] * acc[:2] / (acc[2] + params.gravity)).mean(axis=1)
    assert np.linalg.norm(held.foot[:2] - goal) < 1e-9
    assert np.linalg.norm(mean - goal) < 2e-3
    assert np.linalg.norm(held.target_next - target(0, 0)) > 0.05


def test_the_path_follows_a_pushed_com_to_within_its_bound():
    stick = Joystick(pos=np.array([0.0, 0.0]), yaw=0.3, vel=np.array([2.0, 0.0]))
    goal = stick.touchdown_target(0.2, LEFT, 0.03)
    stick.follow(goal + (0.05, -0.05), 0.2, LEFT, 0.03, 0.15)  # within 0.15 m: unchanged
    assert np.array_equal(stick.touchdown_target(0.2, LEFT, 0.03), goal)
    pushed = goal + np.array((0.1, 0.4))
    stick.follow(pushed, 0.2, LEFT, 0.03, 0.15)
    moved = stick.touchdown_target(0.2, LEFT, 0.03)
    assert math.isclose(np.linalg.norm(pushed - moved), 0.15, rel_tol=1e-12)
    a, b = pushed - goal, moved - goal
    assert abs(a[0] * b[1] - a[1] * b[0]) < 1e-12  # moved straight towards the CoM


def test_a_velocity_error_beyond_its_bound_goes_into_the_shaped_command():
    yaw = 0.5
    stick = Joystick(yaw=yaw, vel=np.array([2.0, 0.0]), max_accel=1.0)
    assert np.array_equal(stick.absorb(np.array([0.2, 0.1]), 0.3), np.zeros(2))
    taken = stick.absorb(np.array([0.0, 0.8]), 0.3)  # world +y
    assert np.allclose(taken, (0.0, 0.5), atol=1e-15)
    world = np.array([math.cos(yaw) * stick.vel[0] - math.sin(yaw) * stick.vel[1],
                      math.sin(yaw) * stick.vel[0] + math.cos(yaw) * stick.vel[1]])
    assert np.allclose(world, (2.0 * math.cos(yaw), 2.0 * math.sin(yaw) + 0.5), atol=1e-12)
