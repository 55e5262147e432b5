"""The BID template runs the 50 kg URDF biped in MuJoCo (controllers/biped3d.toml, 1 kHz),
every run from standing with the command a user types (``bid-wbc run --robot biped3d --speed
V,0 --duration 20``; the controller's command shaping, not a ramp in a scenario): steady
running at 1, 2 and 3 m/s, backwards, sideways, turning, pushes, the default scenario.  Every
number comes from the log's raw fields (see tests/mb_measure.py), not from the controller's own
bookkeeping."""
from __future__ import annotations

import functools

import numpy as np
import pytest

from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, load_scenario
from bid_wbc.sim import ForceWindow

import mb_measure as mb


@functools.lru_cache(maxsize=None)
def run(vx: float, duration: float, yaw_rate: float = 0.0, push: tuple | None = None,
        vy: float = 0.0):
    """``bid-wbc run --robot biped3d --speed vx,vy [--yaw-rate W] [--push F@T0:T1]
    --duration D``: the default scenario's start (standing), the typed command held."""
    scenario = load_scenario("default").with_overrides(
        joystick=JoystickSchedule.constant(vx, vy, yaw_rate), duration=duration, name="constant",
        pushes=(ForceWindow(*push),) if push else ())
    result = simulate("biped3d", scenario, RunOptions(robot="biped3d"))
    assert result.summary["status"] == "ok", result.summary["reason"]
    return result.log


# (speed [m/s], touch-down error mean after the first 3 s) from the acceptance list
STEADY = [(1.0, 0.03), (2.0, 0.05), (3.0, 0.07)]


@pytest.mark.parametrize("speed, td_mean", STEADY)
def test_steady_running_from_standing(speed, td_mean):
    log = run(speed, 20.0)
    steps = mb.stances(log)
    assert len(steps) >= 40
    legs = [int(log["stance_leg"][a]) for a, _ in steps]
    assert all(x != y for x, y in zip(legs, legs[1:])), "legs must alternate"
    assert abs(mb.mean_speed_last(log, 10.0) - speed) <= 0.1 * speed
    times, com_error, foot_error = mb.touchdown_errors(log)
    late = times >= 3.0
    assert com_error[late].mean() < td_mean and com_error[late].max() < 0.10
    assert foot_error[late].max() < 0.02
    assert max(mb.slips(log, skip=2)) < 0.015
    after = log["t"] >= 3.0
    assert mb.tilt_deg(log)[after].max() < 10.0
    assert mb.stride_heading_errors(log, after=3.0).max() < 0.05
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d")


@pytest.mark.parametrize("speed", [(-1.0, 0.0), (0.0, 0.8)])
def test_backwards_and_sideways_from_standing(speed):
    log = run(speed[0], 12.0, vy=speed[1])
    assert len(mb.stances(log)) >= 25
    after = log["t"] >= 3.0
    assert mb.tilt_deg(log)[after].max() < 12.0
    assert mb.stride_heading_errors(log, after=3.0).max() < 0.10
    # the CoM moves with the command: the last 6 s' mean velocity within 10 % of it
    late = log["t"] >= 6.0
    assert np.linalg.norm(log["com_vel"][late, :2].mean(axis=0) - speed) < 0.1 * np.hypot(*speed)


@pytest.mark.parametrize("speed", [1.0, 2.0])
def test_measured_com_force_tracks_the_template(speed):
    """MuJoCo's ground force on the robot is the template's F_leg,des (28) in stance: within
    10 % RMS of its peak."""
    assert np.median(mb.force_tracking(run(speed, 20.0))) < 0.10


def test_turning():
    log = run(1.5, 12.0, yaw_rate=0.5)
    assert len(mb.stances(log)) >= 20
    assert mb.tilt_deg(log)[log["t"] >= 3.0].max() < 12.0
    assert mb.stride_heading_errors(log, after=3.0).max() < 0.10
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d")


PUSHES = [(1.0, (0.0, 50.0, 0.0), 0.3), (2.0, (0.0, 50.0, 0.0), 0.3), (1.0, (100.0, 0.0, 0.0), 0.2)]


@pytest.mark.parametrize("speed, force, duration", PUSHES)
def test_pushes_are_rejected(speed, force, duration):
    start = 5.0
    log = run(speed, 10.0, push=(force, start, start + duration))
    times, com_error, _ = mb.touchdown_errors(log)
    recovered = times > start + duration + 3.0
    assert recovered.any() and np.all(com_error[recovered] < 0.03)
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d")


# 200 N for 0.2 s (40 N s: 0.8 m/s on the 50 kg robot) from the acceptance list
PUSHES_40_NS = [(0.0, 200.0, 0.0), (0.0, -200.0, 0.0), (200.0, 0.0, 0.0), (-200.0, 0.0, 0.0)]


@pytest.mark.parametrize("speed, force", [(2.0, f) for f in PUSHES_40_NS]
                         + [(3.5, f) for f in PUSHES_40_NS[:2]],
                         ids=["2-left", "2-right", "2-forward", "2-backward", "3.5-left",
                              "3.5-right"])
def test_40_Ns_pushes(speed, force):
    """``bid-wbc run --robot biped3d --speed V,0 --duration 12 --push F@6:6.2``: 40 N s to
    either side, forwards and backwards at 2 m/s, to either side at 3.5 m/s (Wensing and Orin's
    3D-SLIP humanoid rejected 40 N s lateral at 3.5 m/s): no fall; the touch-down errors are
    back under 5 cm within 3 s; no QP fallback, torques within limits."""
    start, end = 6.0, 6.2
    log = run(speed, 12.0, push=(force, start, end))
    times, com_error, _ = mb.touchdown_errors(log)
    recovered = times > end + 3.0
    assert recovered.any() and np.all(com_error[recovered] < 0.05)
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d")


def step_scenario(tmp_path, keyframes, duration: float) -> str:
    """A scenario file as a user writes it: the joystick's keyframes held (``"step"``)."""
    path = tmp_path / "steps.toml"
    rows = ", ".join("[" + ", ".join(f"{x:g}" for x in row) + "]" for row in keyframes)
    path.write_text(f'description = "joystick steps"\nduration = {duration:g}\ndt = 0.001\n'
                    f'[joystick]\ninterpolation = "step"\nkeyframes = [{rows}]\n')
    return str(path)


@pytest.mark.parametrize("keyframes", [
    [[0.0, 3.0, 0.0, 0.0], [6.0, 0.0, 0.0, 0.0]],     # 3 m/s, then a stop at 6 s
    [[0.0, 2.0, 0.0, 0.0], [6.0, 0.0, 2.0, 0.0]],     # 2 m/s forward, then 2 m/s sideways
], ids=["stop", "forward_to_sideways"])
def test_joystick_steps(tmp_path, keyframes):
    """``bid-wbc run --robot biped3d --scenario steps.toml`` with the joystick stepped at 6 s:
    no fall, and the CoM ends at the last command (mean velocity of the last 2 s)."""
    result = simulate("biped3d", step_scenario(tmp_path, keyframes, 12.0),
                      RunOptions(robot="biped3d"))
    assert result.summary["status"] == "ok", result.summary["reason"]
    log = result.log
    late = log["t"] >= 10.0
    velocity = log["com_vel"][late, :2].mean(axis=0)
    assert np.linalg.norm(velocity - keyframes[-1][1:3]) < 0.25
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d")


def test_the_default_scenario_runs_on_the_biped():
    """``bid-wbc run --robot biped3d`` (the default scenario: accelerate to 2 m/s, turn at
    0.5 rad/s, then 150 N for 0.3 s, 45 N s, along the start's lateral axis, which after the turn
    points along the heading): no fall, no QP fallback, torques within limits."""
    result = simulate("biped3d", "default", RunOptions(robot="biped3d"))
    assert result.summary["status"] == "ok", result.summary["reason"]
    mb.assert_no_fallback_and_torques_within_limits(result.log, "biped3d")


def test_top_speed():
    """``bid-wbc run --robot biped3d --scenario top_speed``: a 0.5 m/s^2 ramp from standing to
    5 m/s, held 5 s: no fall, tilt < 15 degrees, no QP fallback, torques within limits; the last
    5 s at 5 m/s within 5 %, every stance there 0.13 s long (controllers/biped3d.toml's
    stance_time_schedule: 0.15 s up to 3.5 m/s, 0.13 s from 4.5 m/s)."""
    result = simulate("biped3d", "top_speed", RunOptions(robot="biped3d"))
    assert result.summary["status"] == "ok", result.summary["reason"]
    log = result.log
    assert mb.tilt_deg(log).max() < 15.0
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d")
    late = log["t"] >= 10.0
    assert abs(np.linalg.norm(log["com_vel"][late, :2].mean(axis=0)) - 5.0) < 0.25
    durations = [b - a for a, b in mb.stances(log) if log["t"][a] >= 10.0 and b < len(log["t"])]
    assert len(durations) >= 8 and set(durations) == {130}


def test_a_slalom():
    """``bid-wbc run --robot biped3d --scenario slalom``: the yaw rate switched between +1 and
    -1 rad/s every 2 s at 2 m/s (the joystick held, ``interpolation = "step"``), 12 s from
    standing: no fall, no QP fallback, torques within limits."""
    result = simulate("biped3d", "slalom", RunOptions(robot="biped3d"))
    assert result.summary["status"] == "ok", result.summary["reason"]
    mb.assert_no_fallback_and_torques_within_limits(result.log, "biped3d")


def test_biped3d_point_runs_from_standing_on_its_own_controller(tmp_path):
    """``bid-wbc run --robot biped3d_point --speed 1,0 --duration 20`` as typed (the shipped
    controllers/biped3d_point.toml: tune's alternating gait with its overrides): no fall, one foot
    on the ground in every stance, left and right in turn, the typed speed, torques within the
    URDF's limits."""
    from bid_wbc.cli import main

    out = tmp_path / "run"
    assert main(["run", "--robot", "biped3d_point", "--speed", "1,0", "--duration", "20",
                 "--out", str(out), "--quiet"]) == 0
    log = dict(np.load(out / "log.npz"))
    assert log["t"][-1] >= 19.99
    assert len(mb.stances(log)) >= 40
    mb.assert_one_foot_each_stance_alternating(log)
    assert abs(mb.mean_speed_last(log, 10.0) - 1.0) <= 0.1
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d_point")
