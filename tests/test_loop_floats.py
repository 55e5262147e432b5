"""The multibody loop's per-tick shortcuts give the numbers of the expressions they replace, to
the bit (the whole loop: benchmarks/check_logs.py): the feet's positions from one gather, the
reach's foothold and the shaped joystick on Python floats, the kept stance previews' target
keys."""
from __future__ import annotations

import math

import numpy as np
import pytest

from bid_wbc.robot import load_robot
from bid_wbc.template import Joystick
from bid_wbc.template.planner import _exact_key
from bid_wbc.template.reach import LEFT, FootReach
from bid_wbc.wbc import WbcSettings, compiled
from bid_wbc.wbc.multibody import MultibodyController

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("compiled_tick", [False, True])
def test_frame_positions_are_the_frames_positions(compiled_tick):
    if compiled_tick and not compiled.AVAILABLE:
        pytest.skip(f"the compiled tick is not built: {compiled.unavailable_reason()}")
    robot = load_robot("biped3d")
    wbc = MultibodyController(robot, WbcSettings(compiled=compiled_tick))
    q = robot.configuration_from_com(np.array([0.1, -0.2, 1.0]))
    q[7:] += RNG.normal(0.0, 0.2, q.size - 7)
    wbc.observe(q, RNG.normal(0.0, 0.5, robot.nv))
    feet = wbc.state.frame_positions(robot.foot_frames)
    expected = np.array([wbc.state.frame_position(name) for name in robot.foot_frames])
    assert feet.shape == (2, 3) and feet.tobytes() == expected.tobytes()


def _foothold_arrays(reach, leg, pos_td, vel_td, yaw, stance_time, cmp_mean):
    """FootReach.foothold written on numpy arrays and scalars (the reference)."""
    c, s = np.cos(yaw), np.sin(yaw)
    origin = np.asarray(pos_td[:2], dtype=float)
    step_world = np.asarray(vel_td[:2], dtype=float) * stance_time
    step = np.array((c * step_world[0] + s * step_world[1],
                     -s * step_world[0] + c * step_world[1]))
    x_low, x_high = min(step[0] - reach.forward, reach.forward), reach.forward
    side = 1.0 if leg == LEFT else -1.0
    y_bounds = sorted((0.5 * step[1] - side * reach.inward, 0.5 * step[1] + side * reach.outward))
    rel = np.asarray(cmp_mean, dtype=float) - origin
    x, y = c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]
    x_in, y_in = min(max(x, x_low), x_high), min(max(y, y_bounds[0]), y_bounds[1])
    if x_in == x and y_in == y:
        return float(cmp_mean[0]), float(cmp_mean[1])
    return (float(origin[0] + c * x_in - s * y_in), float(origin[1] + s * x_in + c * y_in))


def test_the_reach_on_floats_is_the_reach_on_arrays():
    reach = FootReach(0.33, 0.02, 0.35)
    for _ in range(2000):
        leg, yaw = int(RNG.integers(2)), float(RNG.uniform(-4.0, 4.0))
        pos, vel = RNG.normal(0.0, 1.0, 3), RNG.normal(0.0, 2.0, 3)
        cmp_mean = tuple((pos[:2] + RNG.normal(0.0, 0.3, 2)).tolist())
        got = reach.foothold(leg, tuple(pos.tolist()), tuple(vel.tolist()), yaw, 0.15)(cmp_mean)
        want = _foothold_arrays(reach, leg, pos, vel, yaw, 0.15, np.array(cmp_mean))
        assert np.array(got).tobytes() == np.array(want).tobytes()


def test_the_shaped_joystick_on_floats_is_the_vector_step():
    joystick = Joystick(max_accel=1.0, time_constant=0.5)
    vel = joystick.vel.copy()
    for k in range(300):
        typed = RNG.normal(0.0, 2.0, 2) if k % 50 == 0 else joystick.target_vel
        joystick.command(typed, 0.0)
        step = joystick.target_vel - vel  # Joystick.integrate's vector expressions
        size = math.hypot(step[0], step[1])
        limit = min(1.0, size / 0.5) * 1e-3
        vel += step if size <= limit else step * (limit / size)
        joystick.integrate(1e-3)
        assert joystick.vel.tobytes() == vel.tobytes()


def test_a_target_key_tells_the_zeros_apart():
    assert _exact_key((0.0, 0.0)) != _exact_key((-0.0, 0.0))
    assert _exact_key((0.0, -0.0)) != _exact_key((0.0, 0.0))
    assert _exact_key((0.0, 1.5)) == _exact_key((0.0, 1.5))
    assert _exact_key((0.25, 1.5)) == (0.25, 1.5)
