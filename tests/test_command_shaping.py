"""Command shaping (``[template] command_accel``, ``command_yaw_accel``): the joystick's
commanded velocity and yaw rate approach the typed ones at bounded rates; without the keys the
paper's joystick (a command takes effect at once) is unchanged."""
from __future__ import annotations

import math

import numpy as np
import pytest

from bid_wbc.config import load_controller, template_from_table
from bid_wbc.errors import ConfigError
from bid_wbc.template import Joystick

DT = 1e-3


def _drive(joystick: Joystick, vel, yaw_rate, seconds: float):
    """Hold a typed command for ``seconds``; the commanded velocities of every tick."""
    vels, rates = [], []
    for _ in range(round(seconds / DT)):
        joystick.command(vel, yaw_rate)
        vels.append(joystick.vel.copy())
        rates.append(joystick.yaw_rate)
        joystick.integrate(DT)
    return np.array(vels), np.array(rates)


def test_a_step_becomes_a_ramp_at_the_set_rates():
    joystick = Joystick(max_accel=1.0, max_yaw_accel=2.0)
    vels, rates = _drive(joystick, (2.0, 0.0), 0.5, 3.0)
    assert vels[0].tolist() == [0.0, 0.0] and rates[0] == 0.0  # from standing
    step = np.linalg.norm(np.diff(vels, axis=0), axis=1)
    assert step.max() <= 1.0 * DT * (1 + 1e-12)
    # the ramp takes v / a = 2 s and 0.25 s, then holds the typed command exactly
    reached = np.flatnonzero(np.all(vels == (2.0, 0.0), axis=1))[0]
    assert reached == pytest.approx(2000, abs=1)
    assert np.flatnonzero(rates == 0.5)[0] == pytest.approx(250, abs=1)
    assert np.abs(np.diff(rates)).max() <= 2.0 * DT * (1 + 1e-12)


def test_a_vector_step_moves_straight_towards_the_target():
    joystick = Joystick(vel=(2.0, 0.0), max_accel=1.0)
    vels, _ = _drive(joystick, (0.0, 2.0), 0.0, 1.0)
    # on the segment from (2, 0) to (0, 2): vx + vy = 2, travelled at 1 m/s^2
    assert np.allclose(vels.sum(axis=1), 2.0, atol=1e-12)
    assert np.linalg.norm(vels[-1] - (2.0, 0.0)) == pytest.approx(0.999, abs=1e-9)


def test_the_path_integrates_the_shaped_command():
    """The nominal path is the integral of the commanded (shaped) velocity: from rest at
    a = 1 m/s^2 to 2 m/s, the position after 3 s is 1/2 a t^2 + v (3 - t) = 2 + 2 = 4 m (the
    tick-wise sum is exact for a piecewise-constant velocity; the ramp adds half a tick)."""
    joystick = Joystick(max_accel=1.0)
    _drive(joystick, (2.0, 0.0), 0.0, 3.0)
    exact = sum(min(k * DT, 2.0) for k in range(3000)) * DT
    assert joystick.pos[0] == pytest.approx(exact, rel=1e-12)
    assert exact == pytest.approx(4.0, abs=2e-3)


def test_without_limits_a_command_takes_effect_at_once():
    shaped_off, plain = Joystick(), Joystick()
    plain.vel[:] = (1.5, -0.5)
    plain.yaw_rate = 0.3
    shaped_off.command((1.5, -0.5), 0.3)
    assert shaped_off.vel.tolist() == plain.vel.tolist() and shaped_off.yaw_rate == 0.3
    shaped_off.integrate(DT)
    plain.integrate(DT)
    assert shaped_off.pos.tolist() == plain.pos.tolist() and shaped_off.yaw == plain.yaw


def test_only_the_yaw_rate_shaped():
    joystick = Joystick(max_yaw_accel=1.0)
    joystick.command((3.0, 0.0), 1.0)
    assert joystick.vel.tolist() == [3.0, 0.0] and joystick.yaw_rate == 0.0
    joystick.integrate(0.5)
    assert joystick.yaw_rate == pytest.approx(0.5)


@pytest.mark.parametrize("value", [0.0, -1.0, math.inf, math.nan])
def test_joystick_rejects_bad_rates(value):
    with pytest.raises(ValueError, match="max_accel"):
        Joystick(max_accel=value)


BASE = {"mass": 50.0, "apex_height": 1.1, "touchdown_height": 1.0, "stance_time": 0.15,
        "sway_offset": 0.06, "apex_td_min": 0.05}


@pytest.mark.parametrize("key", ["command_accel", "command_yaw_accel"])
@pytest.mark.parametrize("value", [0.0, -2.0, "fast", True, 1e6])
def test_controller_files_reject_bad_rates(key, value):
    with pytest.raises(ConfigError, match=f"template.{key}"):
        template_from_table({**BASE, key: value})


def test_the_paper_takes_commands_at_once_and_biped3d_shapes_them():
    paper = load_controller("paper").template
    assert paper.command_accel is None and paper.command_yaw_accel is None
    biped = load_controller("biped3d").template
    assert biped.command_accel == 1.0 and biped.command_yaw_accel == 2.0
    assert template_from_table(dict(BASE)).command_accel is None


def test_a_time_constant_ends_the_ramp_smoothly():
    """Rate min(a, |error| / tau): far from the target the ramp at a, within a tau of it an
    exponential approach, so the acceleration never jumps from a to 0."""
    joystick = Joystick(max_accel=1.0, time_constant=0.5)
    vels, _ = _drive(joystick, (2.0, 0.0), 0.0, 6.0)
    accel = np.diff(vels[:, 0]) / DT
    assert accel[:1000].min() == pytest.approx(1.0)  # still 0.5 m/s from the target at 1.5 s
    # after that the error decays as exp(-t / tau): 0.5 exp(-1) m/s half a second later
    assert 2.0 - vels[2000, 0] == pytest.approx(0.5 * math.exp(-1.0), rel=2e-3)
    assert np.abs(np.diff(accel)).max() < 0.01  # no jump in the acceleration
    assert 2.0 - vels[-1, 0] < 1e-3
