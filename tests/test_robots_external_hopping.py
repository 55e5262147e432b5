"""Two-foot hopping in place with robots nobody here built (example-robot-data's G1 and Bolt):
controllers/g1_hop.toml and controllers/bolt.toml on MuJoCo, measured from the log's raw fields
(tests/mb_measure.py)."""
from __future__ import annotations

import functools

import numpy as np
import pytest

import mb_measure as mm
from bid_wbc.robot import load_robot
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario

UPPER_BODY = ("waist", "shoulder", "elbow", "wrist")


@functools.lru_cache(maxsize=None)
def hop(robot: str, seconds: float, gait: str | None = None, controller: str | None = None):
    """``bid-wbc run --robot ROBOT [--controller CONTROLLER] [--gait GAIT] --speed 0,0``."""
    scenario = Scenario(duration=seconds, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                        name="hop")
    return simulate(controller or robot, scenario, RunOptions(robot=robot, gait=gait))


def check_torques(log, robot):
    limits = load_robot(robot).torque_limits
    assert np.all(np.abs(log["tau"]) <= limits * (1 + 1e-9))


def test_g1_hops_ten_times_within_its_limits():
    """``bid-wbc run --robot g1 --controller g1_hop --speed 0,0``: the hopper tuned for two
    feet (controllers/g1_hop.toml)."""
    result = hop("g1", 3.0, controller="g1_hop")
    log = result.log
    assert result.summary["status"] == "ok"
    assert len(mm.apexes(log)) >= 10
    assert np.all(log["qp_status"] != 2), "a QP fell back"
    check_torques(log, "g1")
    assert max(mm.slips(log)) < 5e-3
    assert mm.tilt_deg(log).max() < 5.0
    heights = mm.apexes(log)
    design = 0.70  # controllers/g1_hop.toml: z_floor + apex_height [m]
    assert np.all(np.abs(heights[2:] - design) < 0.01), heights  # from the 3rd hop
    robot = load_robot("g1")
    upper = [i for i, name in enumerate(robot.actuated_joints) if name.startswith(
        tuple(f"{side}{part}" for side in ("", "left_", "right_") for part in UPPER_BODY))]
    assert len(upper) == 17
    deviation = np.abs(log["q"][:, 7:] - robot.posture[7:])[:, upper].max()
    assert deviation < 0.3  # the posture task holds the arms and waist (measured 0.24 rad)


def test_bolt_hops_ten_times_without_falling_within_its_limits():
    """``bid-wbc run --robot bolt --speed 0,0 --gait two_feet``: the shipped controller (tuned
    for running on alternating legs) hopping on both feet."""
    result = hop("bolt", 3.0, gait="two_feet")
    log = result.log
    assert result.summary["status"] == "ok"
    assert len(mm.apexes(log)) >= 10
    assert np.all(log["qp_status"] != 2)
    check_torques(log, "bolt")
    assert np.abs(log["tau"]).max() < 2.7  # the real actuators' ~2.7 N m, too (URDF: 1000)
    heights = mm.apexes(log)
    design = 0.39  # controllers/bolt.toml: z_floor + apex_height [m]
    assert np.all(np.abs(heights[2:] - design) < 0.03 * design), heights  # from the 3rd hop


def test_bolt_runs_on_alternating_legs():
    """``bid-wbc run --robot bolt --speed 0.5,0 --duration 20`` as typed (the shipped
    controllers/bolt.toml: tune's alternating gait with its overrides): no fall, one foot on
    the ground in every stance, left and right in turn, no QP fallback, torques within the
    URDF's limits; it moves at the command's speed (the last 10 s within 15 % of 0.5 m/s)."""
    scenario = Scenario(duration=20.0, joystick=JoystickSchedule.constant(0.5, 0.0, 0.0),
                        name="run")
    result = simulate("bolt", scenario, RunOptions(robot="bolt"))
    assert result.summary["status"] == "ok", result.summary["reason"]
    log = result.log
    assert len(mm.stances(log)) >= 100
    mm.assert_one_foot_each_stance_alternating(log)
    assert np.all(log["qp_status"] != 2)
    check_torques(log, "bolt")
    assert abs(mm.mean_speed_last(log, 10.0) - 0.5) < 0.15 * 0.5


G1_RUN = "bid-wbc run --robot g1"


def _g1_run(tmp_path, extra: str):
    """The log of ``G1_RUN + extra`` typed on the command line."""
    import shlex

    from bid_wbc.cli import main
    from bid_wbc.log import load_log

    out = tmp_path / "run"
    argv = shlex.split(G1_RUN + extra)[1:] + ["--out", str(out), "--quiet"]
    assert main(argv) == 0, (out / "summary.json").read_text()
    return load_log(out / "log.npz")


@pytest.mark.parametrize("speed", [1.0, 2.0])
def test_g1_runs_on_alternating_legs(tmp_path, speed):
    """``bid-wbc run --robot g1 --speed V,0 --duration 20`` from standing, V = 1 and 2 m/s
    (controllers/g1.toml: tune's alternating controller with the overrides of
    controllers/overrides/g1.toml): the G1's running rows: no fall, one foot on the ground in
    each stance (after the first 0.1 s, standing on both), left and right in turn, the last 10
    s' mean speed within 10 % of V; after the first 3 s the touch-down CoM within 5 cm of the
    template's target on average, slip < 1.5 cm, tilt < 10 degrees; no QP fallback, torques
    within the URDF's limits."""
    log = _g1_run(tmp_path, f" --speed {speed:g},0 --duration 20")
    assert float(log["t"][-1]) > 19.99
    assert len(mm.stances(log)) >= 60
    mm.assert_one_foot_each_stance_alternating(log, after=0.1)  # it starts on both feet
    assert abs(mm.mean_speed_last(log, 10.0) - speed) < 0.1 * speed
    times, com_error, _ = mm.touchdown_errors(log)
    assert com_error[times >= 3.0].mean() < 0.05
    assert max(mm.slips(log, skip=2)) < 0.015
    assert mm.tilt_deg(log)[log["t"] >= 3.0].max() < 10.0
    assert np.all(log["qp_status"] != 2)
    check_torques(log, "g1")


def test_g1_running_turns(tmp_path):
    """``bid-wbc run --robot g1 --speed 1,0 --yaw-rate 0.5 --duration 12``: no fall, the
    torso's heading within 0.1 rad of the joystick's averaged over each stride (after the first
    2 s), no QP fallback, torques within the URDF's limits."""
    log = _g1_run(tmp_path, " --speed 1,0 --yaw-rate 0.5 --duration 12")
    assert float(log["t"][-1]) > 11.99
    assert mm.stride_heading_errors(log).max() < 0.1
    assert np.all(log["qp_status"] != 2)
    check_torques(log, "g1")


def test_g1_running_takes_a_lateral_push(tmp_path):
    """``bid-wbc run --robot g1 --speed 1,0 --push 0,50,0@8:8.2`` (the
    default 12 s): no fall, no QP fallback, torques within the URDF's limits."""
    log = _g1_run(tmp_path, " --speed 1,0 --push 0,50,0@8:8.2")
    assert float(log["t"][-1]) > 11.99
    assert float(np.abs(log["f_ext"][:, 1]).max()) == pytest.approx(50.0)  # the push is applied
    assert np.all(log["qp_status"] != 2)
    check_torques(log, "g1")
