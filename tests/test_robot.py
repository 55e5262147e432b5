"""Robot loader: the shipped point mass, and every error names its field."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from bid_wbc.errors import BidError, ConfigError
from bid_wbc.resources import data_dir
from bid_wbc.robot import load_robot

SHIPPED = data_dir("robots") / "point_mass_biped"

POINT_MASS_TOML = """
urdf = "robot.urdf"
root_joint = "{root}"
[contact]
model = "massless_leg_point_foot"
foot_frames = {{ left = "{left}", right = "right_foot" }}
leg_attachment = "base"
mu = {mu}
max_leg_force = {fmax}
{extra}
"""


def write_robot(tmp_path: Path, root="translation", left="left_foot", mu=1.0, fmax=3000.0,
                extra="", urdf_text: str | None = None) -> Path:
    folder = tmp_path / "robot"
    folder.mkdir(exist_ok=True)
    if urdf_text is None:
        shutil.copy(SHIPPED / "robot.urdf", folder / "robot.urdf")
    else:
        (folder / "robot.urdf").write_text(urdf_text)
    toml = folder / "robot.toml"
    toml.write_text(POINT_MASS_TOML.format(root=root, left=left, mu=mu, fmax=fmax, extra=extra))
    return toml


def test_point_mass_loads_with_regular_mass_matrix():
    robot = load_robot("point_mass_biped")
    assert robot.name == "point_mass_biped"
    assert (robot.nq, robot.nv, robot.n_actuated) == (3, 3, 0)
    assert robot.mass == pytest.approx(50.0)
    assert robot.contact_model == "massless_leg_point_foot"
    assert robot.foot_frames == ("left_foot", "right_foot")
    assert robot.leg_attachment == "base"
    data = robot.new_data()
    for q in ([0.0, 0.0, 0.0], [0.3, -2.0, 1.1]):
        mass_matrix = pin.crba(robot.model, data, np.array(q))
        np.testing.assert_allclose(mass_matrix, 50.0 * np.eye(3), atol=1e-12)
    # gravity acts on the 50 kg body: h = m g e_z at rest
    np.testing.assert_allclose(pin.nonLinearEffects(robot.model, data, np.zeros(3), np.zeros(3)),
                               [0.0, 0.0, 50.0 * 9.81], atol=1e-9)


def test_configuration_from_com_puts_the_com_there():
    robot = load_robot("point_mass_biped")
    com = np.array([0.4, -0.1, 1.05])
    q, v = robot.state_from_com(com, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(robot.com_position(q), com, atol=1e-12)
    np.testing.assert_allclose(v, [1.0, 2.0, 3.0])


def test_free_flyer_root_loads_the_same_urdf(tmp_path):
    robot = load_robot(write_robot(tmp_path, root="free_flyer"))
    assert (robot.nq, robot.nv, robot.root_nv, robot.n_actuated) == (7, 6, 6, 0)
    com = np.array([1.0, 2.0, 0.9])
    np.testing.assert_allclose(robot.com_position(robot.configuration_from_com(com)), com,
                               atol=1e-12)


def test_foot_frame_lookup_and_unknown_frame_lists_frames():
    robot = load_robot("point_mass_biped")
    assert robot.foot_frame("right") == "right_foot"
    with pytest.raises(ConfigError, match="left_foot"):
        robot.frame_id("knee")


@pytest.mark.parametrize("mu", [-0.5, 0.0])
def test_non_positive_mu_is_rejected(tmp_path, mu):
    with pytest.raises(ConfigError) as info:
        load_robot(write_robot(tmp_path, mu=mu))
    assert "contact.mu" in str(info.value)


@pytest.mark.parametrize("fmax", [0.0, -100.0])
def test_non_positive_max_leg_force_is_rejected(tmp_path, fmax):
    with pytest.raises(ConfigError) as info:
        load_robot(write_robot(tmp_path, fmax=fmax))
    assert "contact.max_leg_force" in str(info.value)


def test_unknown_frame_lists_existing_frames(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_robot(write_robot(tmp_path, left="left_toe"))
    message = str(info.value)
    assert "contact.foot_frames.left" in message and "left_toe" in message
    for frame in ("base", "left_foot", "right_foot"):
        assert frame in message


def test_unknown_keys_are_rejected(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_robot(write_robot(tmp_path, extra="friction = 0.3"))  # lands in [contact]
    assert "contact.friction" in str(info.value)
    toml = write_robot(tmp_path)
    toml.write_text("colour = 'red'\n" + toml.read_text())
    with pytest.raises(ConfigError, match="robot.colour"):
        load_robot(toml)


def test_missing_urdf_is_rejected(tmp_path):
    toml = write_robot(tmp_path)
    (toml.parent / "robot.urdf").unlink()
    with pytest.raises(ConfigError) as info:
        load_robot(toml)
    assert "urdf" in str(info.value) and "no such file" in str(info.value)


def test_invalid_urdf_is_rejected(tmp_path):
    with pytest.raises(ConfigError, match="urdf"):
        load_robot(write_robot(tmp_path, urdf_text="<robot name='x'><link name='base'>"))


def test_unknown_root_joint_is_rejected(tmp_path):
    with pytest.raises(ConfigError, match="root_joint.*translation"):
        load_robot(write_robot(tmp_path, root="floating"))


MASSLESS_URDF = """<?xml version="1.0"?>
<robot name="massless">
  <link name="base"/>
  <link name="left_foot"/><link name="right_foot"/>
  <joint name="l" type="fixed"><parent link="base"/><child link="left_foot"/></joint>
  <joint name="r" type="fixed"><parent link="base"/><child link="right_foot"/></joint>
</robot>
"""


def test_massless_robot_is_rejected(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_robot(write_robot(tmp_path, urdf_text=MASSLESS_URDF))
    assert "urdf" in str(info.value) and "singular" in str(info.value)


def test_point_mass_without_rotational_inertia_on_a_free_flyer_is_rejected(tmp_path):
    # M is singular (rotational block zero): Pinocchio would return NaN without an error
    urdf = (SHIPPED / "robot.urdf").read_text().replace(
        'ixx="0.2" ixy="0.0" ixz="0.0" iyy="0.2" iyz="0.0" izz="0.2"',
        'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"')
    assert load_robot(write_robot(tmp_path, urdf_text=urdf)).mass == 50.0  # translation: fine
    with pytest.raises(ConfigError, match="singular"):
        load_robot(write_robot(tmp_path, root="free_flyer", urdf_text=urdf))


def test_torque_limit_of_unknown_joint_is_rejected(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_robot(write_robot(tmp_path, extra="[limits]\ntorque = { knee = 10.0 }"))
    assert "limits.torque.knee" in str(info.value)


def test_unknown_robot_name_lists_shipped_robots():
    with pytest.raises(ConfigError, match="point_mass_biped"):
        load_robot("no_such_robot")


def test_fixed_root_has_no_com_placement(tmp_path):
    robot = load_robot(write_robot(tmp_path, root="fixed"))
    assert robot.nv == 0
    with pytest.raises(BidError):
        robot.configuration_from_com([0.0, 0.0, 1.0])
