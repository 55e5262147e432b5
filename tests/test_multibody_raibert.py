"""The Raibert baseline on the 50 kg URDF biped in MuJoCo (controllers/biped3d_raibert.toml,
bid_wbc.baseline.multibody): the second template tracked by the same whole-body QP as BID.

The two runs are the command lines of docs/raibert.md as a user types them (``bid-wbc run
--robot biped3d --controller biped3d_raibert --speed V,0 --duration 20``, from standing), through
the CLI's ``main`` with ``--out`` to keep the log and ``--quiet``; every number comes from the
log's raw fields (tests/mb_measure.py), not from the controller's own bookkeeping.
"""
from __future__ import annotations

import json
import math
import shlex

import numpy as np
import pytest

from bid_wbc.baseline.multibody import TOUCHDOWN_SPEED, landing_swing
from bid_wbc.cli import main
from bid_wbc.config import load_controller
from bid_wbc.errors import ConfigError
from bid_wbc.log import load_log
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import Scenario
from bid_wbc.template.swing import swing_state

import mb_measure as mb

COMMAND = "bid-wbc run --robot biped3d --controller biped3d_raibert --speed {v:g},0 --duration 20"
SPEEDS = [1.0, 2.0]
_LOGS: dict = {}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """``run(v)``: the log and summary of COMMAND at ``v`` m/s (each run once per module)."""
    def get(speed: float):
        if speed not in _LOGS:
            out = tmp_path_factory.mktemp(f"raibert_{speed:g}")
            argv = shlex.split(COMMAND.format(v=speed))[1:] + ["--out", str(out), "--quiet"]
            assert main(argv) == 0, (out / "summary.json").read_text()
            summary = json.loads((out / "summary.json").read_text())
            _LOGS[speed] = (load_log(out / "log.npz"), summary)
        return _LOGS[speed]
    return get


@pytest.mark.parametrize("speed", SPEEDS)
def test_runs_from_standing_on_alternating_legs_at_the_command(run, speed):
    log, summary = run(speed)
    assert summary["status"] == "ok" and summary["controller"] == "biped3d_raibert"
    assert log["t"][-1] >= 20.0 - 2e-3  # no fall: every tick of the 20 s
    steps = mb.stances(log)
    assert len(steps) >= 40
    legs = [int(log["stance_leg"][a]) for a, _ in steps]
    assert all(x != y for x, y in zip(legs, legs[1:])), "legs must alternate"
    assert abs(mb.mean_speed_last(log, 10.0) - speed) <= 0.1 * speed


@pytest.mark.parametrize("speed", SPEEDS)
def test_touchdowns_torso_and_torques(run, speed):
    """After the first 3 s: the CoM at each touch-down within 2 cm of the controller's
    expectation on average (5 cm at most), each stance foot within 3 cm of its target, slip
    < 1 cm, tilt < 10 deg, heading within 0.05 rad over a stride; no QP fallback, torques
    within the URDF's limits."""
    log, _ = run(speed)
    times, com_error, foot_error = mb.touchdown_errors(log)
    late = times >= 3.0
    assert com_error[late].mean() < 0.02 and com_error[late].max() < 0.05
    assert foot_error[late].max() < 0.03
    assert max(mb.slips(log, skip=2)) < 0.01
    assert mb.tilt_deg(log)[log["t"] >= 3.0].max() < 10.0
    assert mb.stride_heading_errors(log, after=3.0).max() < 0.05
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d")


@pytest.mark.parametrize("speed", SPEEDS)
def test_each_foot_lands_where_raiberts_law_puts_it(run, speed):
    """From 5 s on (the joystick's shaped command has reached the typed one, heading 0): the
    stance foot at each touch-down is x_f = v T_s / 2 + k_v (v - v_des) from the CoM within
    2 cm per axis, v the CoM velocity at the touch-down, T_s the stance before's duration,
    v_des = (v_cmd, -s_leg V_sway), V_sway = 2 Delta x_com,TD / T_f0."""
    log, _ = run(speed)
    controller = load_controller("biped3d_raibert")
    t, gains = controller.template, controller.raibert
    flight = 2.0 * math.sqrt(2.0 * (t.apex_height - gains.leg_length) / t.gravity)
    sway = 2.0 * t.sway_offset / flight
    steps = mb.stances(log)
    errors = []
    for (a0, b0), (a, _) in zip(steps, steps[1:]):
        if log["t"][a] < 5.0:
            continue
        leg = int(log["stance_leg"][a])
        v = log["com_vel"][a, :2]
        v_des = np.array((speed, -sway if leg == 0 else sway))
        law = v * (log["t"][b0] - log["t"][a0]) / 2.0 + gains.placement_gain * (v - v_des)
        errors.append(log["foot_pos"][a, leg, :2] - log["com_pos"][a, :2] - law)
    assert len(errors) >= 30
    assert np.abs(errors).max() < 0.02


@pytest.mark.parametrize("speed", SPEEDS)
def test_stance_force_is_a_spring_along_the_leg_and_the_plant_applies_it(run, speed):
    """The template's leg force points from the stance foot to the CoM (no moment about the
    CoM: the torso is the QP's angular-momentum task), starts and ends near zero, peaks at a
    spring's 1.5-3.5 kN; MuJoCo's ground force follows it within 10 % RMS (median stance); the
    apexes after 3 s are within 3 cm of the design 1.1 m (the energy thrust)."""
    log, _ = run(speed)
    steps = [s for s in mb.stances(log) if log["t"][s[0]] >= 3.0]
    for a, b in steps:
        leg = int(log["stance_leg"][a])
        force = log["f_leg_des"][a:b]
        axis = log["com_pos"][a:b] - log["foot_pos"][a, leg]
        axis /= np.linalg.norm(axis, axis=1)[:, None]
        along = np.sum(force * axis, axis=1)
        assert np.all(along >= 0.0)
        assert np.linalg.norm(force - along[:, None] * axis, axis=1).max() < 1e-6 * along.max()
        assert along[0] < 0.1 * along.max() and along[-1] < 0.1 * along.max()
        assert 1500.0 < along.max() < 3500.0
    assert np.median(mb.force_tracking(log)) < 0.10
    apexes = mb.apexes({k: log[k][log["t"] >= 3.0] for k in ("phase", "com_pos", "com_vel")})
    assert np.abs(apexes - 1.1).max() < 0.03


def test_the_swing_lands_with_the_touchdown_speed_and_keeps_going_down():
    lift, target, t0, t1, h = np.array((0.0, 0.1, 0.0)), np.array((0.6, 0.1, 0.0)), 1.0, 1.7, 0.12
    speed = TOUCHDOWN_SPEED
    # at lift-off: BID's spline (same position, zero velocity)
    for a, b in zip(landing_swing(lift, target, t0, t1, t0, h, speed),
                    swing_state(lift, target, t0, t1, t0, h)):
        np.testing.assert_allclose(a, b, atol=1e-12)
    # the analytic velocity and acceleration are the position's derivatives
    for t in np.linspace(t0 + 0.01, t1 - 0.01, 7):
        eps = 1e-6
        p0, v0, a0 = landing_swing(lift, target, t0, t1, t - eps, h, speed)
        p1, v1, a1 = landing_swing(lift, target, t0, t1, t + eps, h, speed)
        np.testing.assert_allclose((p1 - p0) / (2 * eps), landing_swing(
            lift, target, t0, t1, t, h, speed)[1], atol=1e-5)
        np.testing.assert_allclose((v1 - v0) / (2 * eps), landing_swing(
            lift, target, t0, t1, t, h, speed)[2], atol=1e-3)
    # at the landing time: on the target, going down at the touch-down speed; then below it
    pos, vel, _ = landing_swing(lift, target, t0, t1, t1 - 1e-9, h, speed)
    np.testing.assert_allclose(pos, target, atol=1e-6)
    np.testing.assert_allclose(vel, (0.0, 0.0, -speed), atol=1e-6)
    pos, vel, _ = landing_swing(lift, target, t0, t1, t1 + 0.02, h, speed)
    np.testing.assert_allclose(pos, target - (0.0, 0.0, 0.02 * speed), atol=1e-12)
    np.testing.assert_allclose(vel, (0.0, 0.0, -speed))


def test_the_shipped_controller_is_biped3d_with_raiberts_gains():
    """The baseline on the same leg: biped3d.toml's QP and design values, raibert.toml's
    gains."""
    controller, bid = load_controller("biped3d_raibert"), load_controller("biped3d")
    point_mass = load_controller("raibert")
    assert controller.kind == "raibert" and controller.wbc == bid.wbc
    assert (controller.raibert.leg_length, controller.raibert.leg_stiffness,
            controller.raibert.placement_gain) == (point_mass.raibert.leg_length,
                                                   point_mass.raibert.leg_stiffness,
                                                   point_mass.raibert.placement_gain)
    # sway_offset is each template's own: BID plans none (docs/robots.md); Raibert's placement
    # keeps the feet 0.03 m out (with none, its 2 m/s stances ended at their peak force)
    for name in ("mass", "apex_height", "stance_time", "swing_height",
                 "min_flight_time", "command_accel", "command_yaw_accel",
                 "command_time_constant"):
        assert getattr(controller.template, name) == getattr(bid.template, name), name


def test_what_the_multibody_raibert_does_not_run_is_refused_before_anything_runs():
    with pytest.raises(ConfigError) as info:
        simulate("biped3d_raibert", Scenario(duration=0.1),
                 RunOptions(robot="biped3d", gait="two_feet"))
    assert info.value.field == "template.gait"
    with pytest.raises(ConfigError) as info:
        simulate("biped3d_raibert", Scenario(duration=0.1),
                 RunOptions(robot="biped3d", tracker="projection"))
    assert info.value.field == "tracker"
