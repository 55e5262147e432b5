"""The posture task's leg rows (``posture_leg_weight``) and a controller's ``[wbc.posture]``
joint angles over the robot.toml's posture."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from bid_wbc.cli import main
from bid_wbc.config import load_controller
from bid_wbc.errors import ConfigError
from bid_wbc.robot import load_robot
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario
from bid_wbc.wbc import WbcSettings
from bid_wbc.wbc.layout import VariableLayout
from bid_wbc.wbc.multibody import MultibodyController

ROOT = Path(__file__).resolve().parent.parent


def chain_to_root(model: pin.Model, joint: int) -> set[int]:
    """The joints from ``joint`` up to (not including) the root joint, by walking the parents."""
    out = set()
    while joint > 1:
        out.add(joint)
        joint = model.parents[joint]
    return out


@pytest.mark.parametrize("name, per_leg", [("biped3d", 6), ("g1", 6), ("bolt", 3)])
def test_leg_rows_are_the_joints_between_the_root_and_each_foot(name, per_leg):
    robot = load_robot(name)
    controller = MultibodyController(robot)
    model = controller.model
    expected = set()
    for frame in robot.foot_frames:
        for joint in chain_to_root(model, model.frames[model.getFrameId(frame)].parentJoint):
            expected.add(robot.actuated_joints.index(model.names[joint]))
    assert set(controller.posture.leg_rows) == expected
    assert len(expected) == 2 * per_leg
    if name == "g1":  # none of the waist and arm joints
        names = {robot.actuated_joints[i] for i in controller.posture.leg_rows}
        assert all(any(k in n for k in ("hip", "knee", "ankle")) for n in names)


def test_the_leg_weight_scales_the_leg_rows_only():
    robot = load_robot("biped3d")
    controller = MultibodyController(robot)
    rng = np.random.default_rng(3)
    q = pin.integrate(controller.model, robot.posture, 0.2 * rng.standard_normal(robot.model.nv))
    controller.observe(q, rng.standard_normal(robot.model.nv))
    task = controller.posture
    layout = VariableLayout(controller.model.nv, (), 0, 9.81, 490.0, 490.0)
    A1, b1 = task.compute(controller.state, layout)
    task.leg_weight = 0.25
    A2, b2 = task.compute(controller.state, layout)
    legs = np.zeros(len(b1), dtype=bool)
    legs[task.leg_rows] = True
    np.testing.assert_allclose(A2[legs], 0.5 * A1[legs])
    np.testing.assert_allclose(b2[legs], 0.5 * b1[legs])
    np.testing.assert_array_equal(A2[~legs], A1[~legs])
    np.testing.assert_array_equal(b2[~legs], b1[~legs])


def test_posture_leg_weight_is_a_per_phase_weight():
    settings = WbcSettings.from_table({"stance": {"posture_leg_weight": 0.5}})
    assert settings.weight("posture_leg_weight", "stance") == 0.5
    assert settings.weight("posture_leg_weight", "flight") == 1.0
    for table, field in [({"posture_leg_weight": -1.0}, "wbc.posture_leg_weight"),
                         ({"stance": {"posture_leg_weight": -0.1}}, "wbc.stance.posture_leg_weight")]:
        with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
            WbcSettings.from_table(table, "ctl.toml")


def test_wbc_posture_table_is_checked():
    settings = WbcSettings.from_table({"posture": {"left_knee_joint": 0.3}})
    assert settings.posture == (("left_knee_joint", 0.3),)
    for table, field in [({"posture": 3}, "wbc.posture"),
                         ({"posture": {"left_knee_joint": "bent"}}, "wbc.posture.left_knee_joint"),
                         ({"posture": {"left_knee_joint": float("nan")}},
                          "wbc.posture.left_knee_joint")]:
        with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
            WbcSettings.from_table(table, "ctl.toml")


def test_with_posture_sets_the_angles_and_the_posture_com():
    robot = load_robot("g1")
    bent = robot.with_posture({"left_knee_joint": 0.3, "right_knee_joint": 0.3})
    model = robot.model
    for side in ("left", "right"):
        idx = model.joints[model.getJointId(f"{side}_knee_joint")].idx_q
        assert bent.posture[idx] == 0.3 and robot.posture[idx] == 0.6
    # every other coordinate is the robot.toml's
    changed = np.flatnonzero(bent.posture != robot.posture)
    assert len(changed) == 2
    com = pin.centerOfMass(model, model.createData(), bent.posture)
    np.testing.assert_allclose(bent.com_posture, com, atol=1e-12)
    assert robot.with_posture({}) is robot
    with pytest.raises(ConfigError, match=r"wbc\.posture\.left_kne.*left_knee_joint"):
        robot.with_posture({"left_kne": 0.3}, "wbc.posture")
    with pytest.raises(ConfigError, match=r"wbc\.posture\.left_knee_joint.*<="):
        robot.with_posture({"left_knee_joint": 9.0}, "wbc.posture")


def test_the_run_starts_at_and_holds_the_controllers_posture():
    """controllers/g1_hop.toml bends the knees 0.3 rad (robots/g1: 0.6): the first logged pose."""
    result = simulate("g1_hop", Scenario(duration=0.01, joystick=JoystickSchedule.constant(0, 0, 0),
                                     name="hop"), RunOptions(robot="g1"))
    robot = load_robot("g1")
    q0 = result.log["q"][0]
    for name, angle in load_controller("g1_hop").wbc["posture"].items():
        idx = robot.model.joints[robot.model.getJointId(name)].idx_q
        assert abs(q0[idx] - angle) < 1e-3, name


def _controller_with(tmp_path, text: str) -> Path:
    path = tmp_path / "g1_bad.toml"
    path.write_text((ROOT / "controllers" / "g1_hop.toml").read_text() + text)
    return path


@pytest.mark.parametrize("extra, words", [
    ("left_kne_joint = 0.3\n", ("wbc.posture.left_kne_joint", "unknown actuated joint")),
    ("left_shoulder_roll_joint = 7.0\n", ("wbc.posture.left_shoulder_roll_joint", "<=")),
])
def test_a_bad_posture_joint_is_one_line_and_exit_2(tmp_path, capsys, extra, words):
    path = _controller_with(tmp_path, extra)  # appended to its [wbc.posture] table
    out = tmp_path / "out"
    status = main(["run", "--robot", "g1", "--controller", str(path), "--duration", "0.01",
                   "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "Traceback" not in err[0], err
    for word in words:
        assert word in err[0], (word, err[0])
    assert not out.exists()  # nothing half-done
