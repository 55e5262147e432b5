"""The shipped multibody robots (biped3d, biped3d_point) and the loader's checks on them.

Geometry is checked against the design numbers of robots/*/generate.py by Pinocchio forward
kinematics and against the URDF's XML read independently here.
"""
from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from bid_wbc.errors import ConfigError
from bid_wbc.resources import data_dir
from bid_wbc.robot import MujocoSettings, load_robot

ROBOTS = data_dir("robots")
LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
EFFORT = (100.0, 300.0, 400.0, 600.0, 300.0, 100.0)


def placement(model, data, name):
    return data.oMf[model.getFrameId(name)]


def fk(robot, q):
    data = robot.new_data()
    pin.framesForwardKinematics(robot.model, data, q)
    return data


# ================================================================= biped3d
def test_biped3d_joints_mass_and_limits():
    robot = load_robot("biped3d")
    expected = tuple(f"{side}_{j}" for side in ("left", "right") for j in LEG_JOINTS)
    assert robot.actuated_joints == expected
    assert (robot.nq, robot.nv, robot.n_actuated) == (19, 18, 12)
    assert robot.root_joint == "free_flyer" and robot.root_link == "torso"
    assert robot.mass == pytest.approx(50.0, rel=1e-9)
    np.testing.assert_array_equal(robot.torque_limits, EFFORT * 2)
    assert robot.contact_model == "rigid_foot"
    assert robot.foot_frames == ("left_sole", "right_sole")
    assert robot.foot_links == ("left_foot", "right_foot")
    assert robot.mu == 0.8 and robot.max_leg_force == 3000.0
    assert robot.mujoco == MujocoSettings(cone="elliptic", impratio=10.0)
    # every moving link has mass (Pinocchio: one inertia per joint)
    masses = [robot.model.inertias[j].mass for j in range(1, robot.model.njoints)]
    assert min(masses) > 0.1
    assert masses[0] == pytest.approx(38.6)


def test_biped3d_torso_inertia_about_its_com():
    robot = load_robot("biped3d")
    torso = robot.model.inertias[1]  # the root joint carries the torso only
    rotational = torso.inertia  # about the torso's CoM, torso axes
    assert rotational[0, 0] >= 3.5 and rotational[1, 1] >= 3.2 and rotational[2, 2] >= 2.0
    hip = robot.model.jointPlacements[robot.model.getJointId("left_hip_pitch")]
    yaw = robot.model.jointPlacements[robot.model.getJointId("left_hip_yaw")]
    hip_z = (yaw * robot.model.jointPlacements[robot.model.getJointId("left_hip_roll")]
             * hip).translation[2]
    assert torso.lever[2] - hip_z == pytest.approx(0.15, abs=0.01)
    assert -0.05 <= hip_z <= 0.0 and yaw.translation[1] == pytest.approx(0.10)


def test_biped3d_straight_leg_lengths():
    robot = load_robot("biped3d")
    data = fk(robot, robot.neutral())
    for side in ("left", "right"):
        hip = data.oMi[robot.model.getJointId(f"{side}_hip_pitch")].translation
        knee = data.oMi[robot.model.getJointId(f"{side}_knee")].translation
        ankle = data.oMi[robot.model.getJointId(f"{side}_ankle_pitch")].translation
        sole = placement(robot.model, data, f"{side}_sole").translation
        assert np.linalg.norm(knee - hip) == pytest.approx(0.52)
        assert np.linalg.norm(ankle - knee) == pytest.approx(0.52)
        assert ankle[2] - sole[2] == pytest.approx(0.07)
        assert hip[2] - sole[2] >= 1.1
        assert abs(hip[1]) == pytest.approx(0.10)


def test_biped3d_joint_signs():
    robot = load_robot("biped3d")
    q = robot.neutral()
    q[7 + LEG_JOINTS.index("knee")] = 0.5
    data = fk(robot, q)
    knee = data.oMi[robot.model.getJointId("left_knee")].translation
    ankle = data.oMi[robot.model.getJointId("left_ankle_pitch")].translation
    assert ankle[0] < knee[0] - 0.2  # positive knee: shank backwards
    q = robot.neutral()
    q[7 + LEG_JOINTS.index("hip_pitch")] = -0.5
    data = fk(robot, q)
    knee = data.oMi[robot.model.getJointId("left_knee")].translation
    assert knee[0] > 0.2  # negative hip pitch: thigh forwards


def urdf_foot_spheres(urdf_path: Path, link: str) -> list[tuple[np.ndarray, float]]:
    """Collision spheres (centre in the link frame, radius) read from the XML here."""
    root = ET.parse(urdf_path).getroot()
    element = next(e for e in root.findall("link") if e.get("name") == link)
    out = []
    for collision in element.findall("collision"):
        xyz = np.array([float(x) for x in collision.find("origin").get("xyz").split()])
        out.append((xyz, float(collision.find("geometry/sphere").get("radius"))))
    return out


def test_biped3d_contact_points_are_the_sole_corners():
    robot = load_robot("biped3d")
    data = fk(robot, robot.posture)
    for leg, side in enumerate(("left", "right")):
        frames = robot.contact_frames[leg]
        assert frames == tuple(f"{side}_sole_c{i}" for i in range(4))
        assert robot.contact_frame_names(side) == frames
        sole = placement(robot.model, data, f"{side}_sole")
        np.testing.assert_allclose(sole.rotation, np.eye(3), atol=1e-12)  # flat foot at posture
        corners = np.array([placement(robot.model, data, f).translation for f in frames])
        # on the sole plane, 0.20 x 0.08 apart, centred on the sole frame
        np.testing.assert_allclose(corners[:, 2], sole.translation[2], atol=1e-12)
        assert np.ptp(corners[:, 0]) == pytest.approx(0.20)
        assert np.ptp(corners[:, 1]) == pytest.approx(0.08)
        np.testing.assert_allclose(corners.mean(axis=0), sole.translation, atol=1e-12)
        np.testing.assert_allclose(robot.contact_points[leg],
                                   [sole.actInv(c) for c in corners], atol=1e-12)
        # = the bottoms of the URDF's collision spheres of the foot link
        foot = placement(robot.model, data, f"{side}_foot")
        bottoms = np.array([foot.act(c) - [0, 0, r] for c, r in
                            urdf_foot_spheres(robot.urdf_path, f"{side}_foot")])
        assert len(bottoms) == 4
        np.testing.assert_allclose(np.sort(bottoms, axis=0), np.sort(corners, axis=0), atol=1e-12)
        # the sole centre is under the ankle, 0 .. 2 cm ahead of it
        ankle = data.oMi[robot.model.getJointId(f"{side}_ankle_roll")].translation
        assert 0.0 <= sole.translation[0] - ankle[0] <= 0.02


def test_biped3d_posture_and_com_placement():
    robot = load_robot("biped3d")
    q = robot.posture
    assert q.shape == (robot.nq,)
    np.testing.assert_array_equal(q[:7], [0, 0, 0, 0, 0, 0, 1])
    joint = dict(zip(robot.actuated_joints, q[7:]))
    assert joint["left_knee"] == 0.7 and joint["right_hip_pitch"] == -0.35
    assert joint["left_hip_roll"] == 0.0
    com = np.array([0.3, -0.2, 1.05])
    q = robot.configuration_from_com(com)
    np.testing.assert_allclose(robot.com_position(q), com, atol=1e-12)
    np.testing.assert_array_equal(q[7:], robot.posture[7:])
    np.testing.assert_allclose(robot.com_position(robot.posture), robot.com_posture, atol=1e-15)


# ================================================================= biped3d_point
def test_biped3d_point_has_one_contact_point_per_foot():
    robot = load_robot("biped3d_point")
    assert robot.n_actuated == 8
    assert robot.actuated_joints[0].startswith("L_")  # Pinocchio's order (the file has R first)
    assert robot.mass == pytest.approx(50.0, rel=1e-9)
    assert robot.foot_frames == ("LF_contact", "RF_contact")
    assert robot.foot_links == ("L_shank", "R_shank")
    assert robot.contact_frames == (("LF_contact_c0",), ("RF_contact_c0",))
    for leg, side in enumerate("LR"):
        np.testing.assert_allclose(robot.contact_points[leg], np.zeros((1, 3)), atol=1e-12)
        data = fk(robot, robot.posture)
        shank = placement(robot.model, data, f"{side}_shank")
        (centre, radius), = urdf_foot_spheres(robot.urdf_path, f"{side}_shank")
        assert radius == 0.005
        contact = placement(robot.model, data, f"{side}F_contact_c0").translation
        # the bottom of the sphere along the shank axis (the foot frame's -z)
        np.testing.assert_allclose(contact, shank.act(centre - [0, 0, radius]), atol=1e-12)
    torso = robot.model.inertias[1].inertia
    assert torso[0, 0] >= 3.5 and torso[1, 1] >= 3.2 and torso[2, 2] >= 2.0
    data = fk(robot, robot.neutral())
    hip = data.oMi[robot.model.getJointId("L_HFE")].translation
    assert hip[2] - placement(robot.model, data, "LF_contact").translation[2] >= 1.1


def test_point_mass_keeps_its_contact_description():
    robot = load_robot("point_mass_biped")
    assert robot.contact_frames == ((), ())
    assert [p.shape for p in robot.contact_points] == [(0, 3), (0, 3)]
    np.testing.assert_array_equal(robot.posture, robot.neutral())
    assert robot.foot_links == ("base", "base")


# ================================================================= bad inputs
def copy_robot(tmp_path: Path, name: str = "biped3d", toml=None, urdf=None) -> Path:
    """A copy of a shipped robot; ``toml`` / ``urdf``: functions text -> broken text."""
    folder = tmp_path / name
    shutil.copytree(ROBOTS / name, folder)
    path = folder / "robot.toml"
    if toml is not None:
        path.write_text(toml(path.read_text()))
    if urdf is not None:
        urdf_path = folder / f"{name}.urdf"
        urdf_path.write_text(urdf(urdf_path.read_text()))
    return path


def error_of(path: Path) -> str:
    with pytest.raises(ConfigError) as info:
        load_robot(path)
    message = str(info.value)
    assert "\n" not in message
    return message


def replace(old: str, new: str, count: int = 1):
    def edit(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, count)
    return edit


def remove_block(tag: str, link: str):
    """Remove the first ``<tag>...</tag>`` block inside ``<link name="link">``."""
    def edit(text: str) -> str:
        start = text.index(f'<link name="{link}">')
        begin = text.index(f"<{tag}>", start)
        end = text.index(f"</{tag}>", begin) + len(f"</{tag}>")
        assert begin < text.index("</link>", start)
        return text[:begin] + text[end:]
    return edit


def test_unknown_foot_frame_lists_frames(tmp_path):
    message = error_of(copy_robot(tmp_path, toml=replace('left = "left_sole"', 'left = "left_toe"')))
    assert "contact.foot_frames.left" in message and "left_toe" in message
    assert "left_sole" in message and "right_foot" in message


def test_unknown_contact_point_frame_lists_frames(tmp_path):
    toml = replace("mu = 0.8", 'points = { left = ["left_heel"] }\nmu = 0.8')
    message = error_of(copy_robot(tmp_path, toml=toml))
    assert "contact.points.left[0]" in message and "left_heel" in message and "left_sole" in message


def test_contact_point_frame_must_be_on_the_foot(tmp_path):
    toml = replace("mu = 0.8", 'points = { left = ["left_shank"] }\nmu = 0.8')
    assert "contact.points.left[0]" in error_of(copy_robot(tmp_path, toml=toml))


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_non_finite_contact_point_is_rejected(tmp_path, value):
    toml = replace("mu = 0.8", f"points = {{ left = [[0.1, {value}, 0.0]] }}\nmu = 0.8")
    message = error_of(copy_robot(tmp_path, toml=toml))
    assert "contact.points.left[0][1]" in message and "finite" in message


def test_listed_points_may_be_collapsed(tmp_path):
    toml = replace("mu = 0.8", "points = { right = [[0.05, 0.0, 0.0], [0.05, 0.0, 0.0], "
                   "[0.1, 0.0, 0.0], 'right_sole'] }\nmu = 0.8")
    robot = load_robot(copy_robot(tmp_path, toml=toml))
    np.testing.assert_allclose(robot.contact_points[1],
                               [[0.05, 0, 0], [0.05, 0, 0], [0.1, 0, 0], [0, 0, 0]])
    assert len(robot.contact_frames[0]) == 4  # left: the default sole corners
    data = fk(robot, robot.posture)
    sole = placement(robot.model, data, "right_sole")
    np.testing.assert_allclose(placement(robot.model, data, "right_sole_c2").translation,
                               sole.act(np.array([0.1, 0, 0])), atol=1e-12)


def test_points_need_the_rigid_foot_model(tmp_path):
    toml = replace('model = "rigid_foot"', 'model = "rigid_point_foot"\npoints = { left = [[0, 0, 0]] }')
    assert "contact.points" in error_of(copy_robot(tmp_path, toml=toml))


def test_rigid_point_foot_uses_the_foot_frame(tmp_path):
    robot = load_robot(copy_robot(tmp_path, toml=replace('model = "rigid_foot"',
                                                            'model = "rigid_point_foot"')))
    assert robot.contact_frames == (("left_sole",), ("right_sole",))


def test_foot_without_collision_sphere_needs_points(tmp_path):
    def urdf(text: str) -> str:
        for _ in range(4):  # the four sole spheres
            text = remove_block("collision", "left_foot")(text)
        return text
    message = error_of(copy_robot(tmp_path, urdf=urdf))
    assert "contact.points.left" in message and "left_foot" in message
    toml = replace("mu = 0.8", "points = { left = [[0.1, 0.04, 0.0], [-0.1, -0.04, 0.0]] }\nmu = 0.8")
    robot = load_robot(copy_robot(tmp_path / "b", toml=toml, urdf=urdf))
    assert len(robot.contact_frames[0]) == 2


def test_unknown_posture_joint_lists_joints(tmp_path):
    message = error_of(copy_robot(tmp_path, toml=replace("left_knee = 0.7", "left_kne = 0.7")))
    assert "posture.joints.left_kne" in message and "left_knee" in message


def test_posture_outside_the_joint_limits_is_rejected(tmp_path):
    message = error_of(copy_robot(tmp_path, toml=replace("left_knee = 0.7", "left_knee = -0.2")))
    assert "posture.joints.left_knee" in message and ">= 0" in message


def test_unknown_limits_joint_lists_joints(tmp_path):
    toml = lambda text: text + "\n[limits]\ntorque = { left_elbow = 50.0 }\n"  # noqa: E731
    message = error_of(copy_robot(tmp_path, toml=toml))
    assert "limits.torque.left_elbow" in message and "left_knee" in message


def test_limits_override_the_urdf(tmp_path):
    toml = lambda text: text + "\n[limits]\ntorque = { right_knee = 250.0 }\n"  # noqa: E731
    robot = load_robot(copy_robot(tmp_path, toml=toml))
    assert robot.torque_limits[robot.actuated_joints.index("right_knee")] == 250.0
    assert robot.torque_limits[robot.actuated_joints.index("left_knee")] == 600.0


def test_moving_link_without_inertial_is_rejected(tmp_path):
    message = error_of(copy_robot(tmp_path, urdf=remove_block("inertial", "left_shank")))
    assert message.startswith("urdf") and "left_shank" in message and "inertial" in message


def test_moving_link_with_zero_mass_is_rejected(tmp_path):
    message = error_of(copy_robot(tmp_path, urdf=replace('<mass value="1.5"/>', '<mass value="0"/>')))
    assert message.startswith("urdf") and "left_shank" in message and "mass" in message


def test_massless_fixed_link_with_collision_is_rejected(tmp_path):
    urdf = replace('<link name="left_sole"/>', '<link name="left_sole"><collision><geometry>'
                   '<sphere radius="0.01"/></geometry></collision></link>')
    message = error_of(copy_robot(tmp_path, urdf=urdf))
    assert message.startswith("urdf") and "left_sole" in message and "collision" in message


@pytest.mark.parametrize("filename", ["package://biped3d/meshes/shank.stl", "meshes/shank.stl"])
def test_missing_mesh_is_rejected_and_found_mesh_accepted(tmp_path, filename):
    urdf = replace('<sphere radius="0.05"/>', f'<mesh filename="{filename}"/>')
    message = error_of(copy_robot(tmp_path, urdf=urdf))
    assert message.startswith("urdf") and filename in message
    toml = copy_robot(tmp_path / "ok", urdf=urdf)
    (toml.parent / "meshes").mkdir()
    (toml.parent / "meshes" / "shank.stl").write_text("solid x\nendsolid x\n")
    assert load_robot(toml).n_actuated == 12


def test_broken_xml_is_one_line_naming_urdf(tmp_path, capfd):
    message = error_of(copy_robot(tmp_path, urdf=lambda text: text[: len(text) // 2]))
    assert message.startswith("urdf") and "XML" in message


def test_urdfdom_error_is_one_line_without_stderr_noise(tmp_path, capfd):
    urdf = replace('<limit lower="0" upper="2.4" effort="600" velocity="30"/>', "")
    message = error_of(copy_robot(tmp_path, urdf=urdf))
    assert message.startswith("urdf") and "left_knee" in message
    assert capfd.readouterr().err == ""


def test_joint_with_unknown_link_is_rejected(tmp_path):
    urdf = replace('<child link="left_shank"/>', '<child link="left_shin"/>')
    message = error_of(copy_robot(tmp_path, urdf=urdf))
    assert message.startswith("urdf") and "left_shin" in message


@pytest.mark.parametrize("line, field", [
    ("timestep = 0.0", "mujoco.timestep"),
    ("friction = -1.0", "mujoco.friction"),
    ("solref = [0.01]", "mujoco.solref"),
    ("solref = [0.01, -1.0]", "mujoco.solref"),
    ("solimp = [0.9, 1.2, 0.001]", "mujoco.solimp"),
    ('integrator = "leapfrog"', "mujoco.integrator"),
    ('cone = "round"', "mujoco.cone"),
    ("damping = 1.0", "mujoco.damping"),
])
def test_bad_mujoco_settings_are_rejected(tmp_path, line, field):
    key = line.split(" = ")[0]

    def toml(text: str) -> str:
        """``line`` in the [mujoco] table, in place of the key's own line there."""
        head, rest = text.split("[mujoco]\n", 1)
        table, *tail = rest.split("\n[", 1)
        kept = [ln for ln in table.splitlines() if not ln.startswith(f"{key} = ")]
        return head + "[mujoco]\n" + line + "\n" + "\n".join(kept) + \
            ("\n[" + tail[0] if tail else "\n")
    assert field in error_of(copy_robot(tmp_path, toml=toml))


def test_mujoco_settings_are_read(tmp_path):
    def toml(text: str) -> str:
        return (text.replace("timestep = 0.001", "timestep = 0.0005")
                .replace('cone = "pyramidal"', 'cone = "elliptic"'))
    settings = load_robot(copy_robot(tmp_path, toml=toml)).mujoco
    assert settings.timestep == 0.0005 and settings.cone == "elliptic"
    assert settings.solimp == (0.9, 0.95, 0.001) and settings.solref == (0.01, 1.0)
