"""Robots nobody here built: Unitree's G1 and ODRI's Bolt from the installed package
``example-robot-data`` (the ``bid-wbc[robots]`` extra; CI installs it).

Loading by name from the package, ``package://`` meshes for Pinocchio, MuJoCo and Meshcat,
the loader's free flyer, frames from ``[frames]``, contact points, the URDF's effort limits, and
the Pinocchio / MuJoCo agreement of ``bid_wbc.check_robot`` (mass, CoM, mass matrix at random
configurations, 1e-6 relative).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from bid_wbc import check_robot as check
from bid_wbc.errors import ConfigError
from bid_wbc.robot import find_package, load_robot, mesh_package_dirs, resolve_mesh

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = find_package("example-robot-data")
G1_URDF = "robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"
BOLT_URDF = "robots/bolt_description/robots/bolt.urdf"


def test_the_package_is_installed():
    """The README's install and CI install example-robot-data; the tests below need it."""
    assert PACKAGE is not None, "example-robot-data is missing: pip install -e '.[dev,robots]'"


def test_the_extra_is_declared_and_installed_by_ci():
    text = (ROOT / "pyproject.toml").read_text()
    assert 'robots = ["example-robot-data>=6.0"]' in text
    assert ".[dev,robots,drake]" in (ROOT / ".ci" / "run").read_text()
    # nothing of theirs is copied here
    for name in ("g1", "bolt"):
        assert sorted(p.name for p in (ROOT / "robots" / name).iterdir()) == ["robot.toml"]


@pytest.mark.parametrize("name, urdf, mass, nv, links", [
    ("g1", G1_URDF, 33.34114202, 35, ("left_ankle_roll_link", "right_ankle_roll_link")),
    ("bolt", BOLT_URDF, 1.25387789, 12, ("FL_FOOT", "FR_FOOT")),
])
def test_loads_by_name_from_the_installed_package(name, urdf, mass, nv, links):
    robot = load_robot(name)
    assert robot.urdf_path == (PACKAGE / urdf).resolve()
    assert not str(robot.urdf_path).startswith(str(ROOT / "robots"))
    assert robot.root_joint == "free_flyer" and robot.nv == nv
    assert robot.model.names[1] == "root_joint"  # the free flyer is the loader's
    assert robot.mass == pytest.approx(mass, rel=1e-12)
    assert robot.foot_links == links
    # the URDF's effort limits, read by Pinocchio itself
    model = pin.buildModelFromUrdf(str(robot.urdf_path), pin.JointModelFreeFlyer())
    np.testing.assert_array_equal(robot.torque_limits, model.effortLimit[6:])


def test_g1_sole_frames_and_contact_points_from_its_collision_spheres():
    robot = load_robot("g1")
    assert robot.foot_frames == ("left_sole", "right_sole")
    for points in robot.contact_points:  # the four 5 mm spheres: bottom points, sole frame
        np.testing.assert_allclose(points, [[-0.05, 0.025, 0], [-0.05, -0.025, 0],
                                            [0.12, 0.03, 0], [0.12, -0.03, 0]], atol=1e-12)
    data = robot.new_data()
    pin.framesForwardKinematics(robot.model, data, robot.posture)
    for leg, foot in enumerate(robot.foot_frames):
        ankle = data.oMf[robot.model.getFrameId(robot.foot_links[leg])]
        sole = data.oMf[robot.model.getFrameId(foot)]
        np.testing.assert_allclose(ankle.actInv(sole.translation), [0.0, 0.0, -0.035],
                                   atol=1e-12)
    assert {"hip", "knee", "ankle"} <= {j.split("_")[1] for j in robot.actuated_joints[:12]}
    limits = dict(zip(robot.actuated_joints, robot.torque_limits))
    assert (limits["left_hip_pitch_joint"], limits["left_knee_joint"],
            limits["left_ankle_pitch_joint"]) == (88.0, 139.0, 35.0)


def test_bolt_point_feet_named_in_robot_toml():
    robot = load_robot("bolt")
    for points in robot.contact_points:
        np.testing.assert_array_equal(points, [[0.0, 0.0, 0.0]])
    data = robot.new_data()
    pin.framesForwardKinematics(robot.model, data, robot.neutral())
    for leg, foot in enumerate(robot.foot_frames):
        ball = data.oMf[robot.model.getFrameId(robot.foot_links[leg])]
        np.testing.assert_allclose(ball.actInv(data.oMf[robot.model.getFrameId(foot)].translation),
                                   [0.0, 0.0, -0.016], atol=1e-12)


@pytest.mark.parametrize("name", ["g1", "bolt"])
def test_every_package_mesh_is_resolved(name):
    import xml.etree.ElementTree as ET

    robot = load_robot(name)
    meshes = ET.parse(robot.urdf_path).getroot().findall(".//mesh")
    assert meshes and all(m.get("filename").startswith("package://example-robot-data/")
                          for m in meshes)
    for mesh in meshes:
        path = resolve_mesh(mesh.get("filename"), robot.urdf_path)
        assert path is not None and path.is_file() and str(path).startswith(str(PACKAGE))
    # Pinocchio (Meshcat's geometry) finds them through mesh_package_dirs
    _, _, visual = pin.buildModelsFromUrdf(str(robot.urdf_path),
                                           [str(p) for p in mesh_package_dirs(robot.urdf_path)],
                                           pin.JointModelFreeFlyer())
    assert visual.ngeoms >= len([m for m in meshes]) // 2
    assert all(Path(g.meshPath).is_file() for g in visual.geometryObjects)


@pytest.mark.parametrize("name", ["g1", "bolt"])
def test_pinocchio_and_mujoco_agree(name):
    report = check.check_robot(name, configurations=8, seed=3)
    assert report.ok
    assert report.mass_error <= 1e-6
    assert report.com_error <= 1e-6
    assert report.mass_matrix_error <= 1e-6
    assert report.configurations == 8


def test_mujoco_feet_are_the_only_colliders():
    import mujoco

    from bid_wbc.sim import build_mujoco_model

    for name, per_foot in (("g1", 4), ("bolt", 1)):
        robot = load_robot(name)
        model, _ = build_mujoco_model(robot, 0.002)
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        feet = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link)
                for link in robot.foot_links}
        colliding = [g for g in range(model.ngeom) if g != floor and model.geom_contype[g]]
        assert {model.geom_bodyid[g] for g in colliding} == feet
        assert len(colliding) == 2 * per_foot
        np.testing.assert_array_equal(model.actuator_ctrlrange[:, 1], robot.torque_limits)


def test_check_robot_command_output_and_exit_codes(tmp_path):
    lines: list[str] = []
    errors: list[str] = []
    assert check.run("g1", out=lines.append, err=errors.append) == 0
    assert not errors and lines[-1].startswith("  OK")
    assert any("mass: Pinocchio 33.341142 kg" in line for line in lines)
    text = (ROOT / "robots" / "g1" / "robot.toml").read_text()
    cases = {
        "package": text.replace('package = "example-robot-data"', 'package = "no-such-robot-data"'),
        "urdf": text.replace("g1_29dof_rev_1_0.urdf", "g1_missing.urdf"),
        "frame": text.replace('parent = "left_ankle_roll_link"', 'parent = "left_ankle_link"'),
    }
    for what, content in cases.items():
        path = tmp_path / what / "robot.toml"
        path.parent.mkdir()
        path.write_text(content)
        errors.clear()
        assert check.run(str(path), out=lines.append, err=errors.append) == 2, what
        assert len(errors) == 1 and "\n" not in errors[0], what


def test_urdf_in_a_package_and_frames_keys(tmp_path, monkeypatch):
    """``urdf = { package, path }`` against BID_WBC_PACKAGE_PATH and ``[frames]``, with the
    shipped biped3d's URDF as a stand-in package."""
    share = tmp_path / "share"
    (share / "my-robots" / "urdf").mkdir(parents=True)
    (share / "my-robots" / "urdf" / "biped.urdf").write_text(
        (ROOT / "robots" / "biped3d" / "biped3d.urdf").read_text())
    monkeypatch.setenv("BID_WBC_PACKAGE_PATH", str(share))
    text = (ROOT / "robots" / "biped3d" / "robot.toml").read_text()
    text = text.replace('urdf = "biped3d.urdf"',
                        'urdf = { package = "my-robots", path = "urdf/biped.urdf" }')
    text += ('\n[frames]\nleft_mid = { parent = "left_foot", xyz = [0.01, 0.0, -0.07] }\n'
             'right_mid = { parent = "right_foot", xyz = [0.01, 0.0, -0.07], '
             'rpy = [0.0, 0.0, 0.0] }\n')
    text = text.replace('foot_frames = { left = "left_sole", right = "right_sole" }',
                        'foot_frames = { left = "left_mid", right = "right_mid" }')
    path = tmp_path / "biped" / "robot.toml"
    path.parent.mkdir()
    path.write_text(text)
    robot = load_robot(path)
    reference = load_robot("biped3d")
    assert robot.urdf_path == (share / "my-robots" / "urdf" / "biped.urdf").resolve()
    assert robot.foot_links == reference.foot_links
    data, ref_data = robot.new_data(), reference.new_data()
    pin.framesForwardKinematics(robot.model, data, robot.posture)
    pin.framesForwardKinematics(reference.model, ref_data, reference.posture)
    for mine, theirs in zip(robot.foot_frames, reference.foot_frames):
        np.testing.assert_allclose(data.oMf[robot.model.getFrameId(mine)].translation,
                                   ref_data.oMf[reference.model.getFrameId(theirs)].translation,
                                   atol=1e-12)
    for leg in range(2):
        np.testing.assert_allclose(robot.contact_points[leg], reference.contact_points[leg],
                                   atol=1e-12)
    bad = {
        "urdf.package": text.replace('package = "my-robots"', 'package = "nope"'),
        "urdf.path": text.replace('path = "urdf/biped.urdf"', 'path = "urdf/nope.urdf"'),
        "frames.left_mid.parent": text.replace('parent = "left_foot"', 'parent = "left_fot"'),
        "frames.left_mid.xyz": text.replace("xyz = [0.01, 0.0, -0.07] }\nright",
                                            "xyz = [0.01, 0.0] }\nright"),
        "frames.left_mid.size": text.replace('parent = "left_foot",', 'parent = "left_foot", size = 1,'),
        "frames.left_sole": text.replace("[frames]\n", '[frames]\nleft_sole = { parent = "left_foot" }\n'),
    }
    for field, content in bad.items():
        path.write_text(content)
        with pytest.raises(ConfigError) as info:
            load_robot(path)
        assert info.value.field == field, (field, str(info.value))


def test_g1_html_recording_embeds_its_meshes(tmp_path):
    """Meshcat draws the G1 with example-robot-data's meshes in a self-contained recording."""
    import re

    from bid_wbc.run import RunOptions, simulate
    from bid_wbc.scenario import JoystickSchedule, Scenario
    from bid_wbc.viz import write_html

    scenario = Scenario(duration=0.1, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                        name="short")
    result = simulate("g1", scenario, RunOptions(robot="g1"))
    page = write_html(result.log, tmp_path / "g1.html", mass=load_robot("g1").mass)
    text = page.read_text()
    assert page.stat().st_size > 5_000_000  # the STL meshes are in the page
    assert not re.search(r"""(src|href)\s*=\s*["']https?://""", text)
