"""Meshcat views of multibody (URDF) robots: the robot drawn from its URDF at the logged q, with
the template's overlays, live, in HTML recordings and in ``bid-wbc view``.

The robot is a small free-flyer biped written here (torso, two legs with a hip pitch and a knee,
box and cylinder visuals, one OBJ mesh).  Expected values come from Pinocchio directly
(``pin.updateGeometryPlacements`` on a model built here from the URDF), not from the scene code.
"""
from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import meshcat
import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from bid_wbc.cli import main
from test_viz import decode_recording   # the HTML parser of the point-mass recording tests
from bid_wbc.viz import (DEFAULT_LOOK_HEIGHT, LiveView, LogFormatError, RecordingWindow, Scene, Style,
                         frame_indices, load_log, log_row, record, replay, validate_log, write_html)

ROOT = "/meshcat/bid"
STYLE = Style()
G = 9.81

URDF = """<?xml version="1.0"?>
<robot name="mini_biped">
  <material name="green"><color rgba="0.1 0.8 0.1 1"/></material>
  <link name="torso">
    <inertial><mass value="10.0"/><inertia ixx="0.2" iyy="0.2" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><box size="0.2 0.3 0.3"/></geometry><material name="green"/></visual>
    <visual><origin xyz="0 0 0.4"/><geometry><mesh filename="head.obj" scale="0.1 0.1 0.1"/></geometry></visual>{extra}
  </link>
{legs}
</robot>
"""
LEG = """
  <link name="{side}_thigh">
    <inertial><origin xyz="0 0 -0.2"/><mass value="2.0"/><inertia ixx="0.02" iyy="0.02" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.2"/><geometry><cylinder length="0.4" radius="0.04"/></geometry></visual>
  </link>
  <link name="{side}_shin">
    <inertial><origin xyz="0 0 -0.2"/><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.2"/><geometry><cylinder length="0.4" radius="0.03"/></geometry></visual>
  </link>
  <link name="{side}_foot">
    <inertial><mass value="0.2"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.03 0 0.01"/><geometry><box size="0.16 0.08 0.02"/></geometry></visual>
  </link>
  <joint name="{side}_hip" type="revolute">
    <parent link="torso"/><child link="{side}_thigh"/><origin xyz="0 {y} 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="100" velocity="20"/>
  </joint>
  <joint name="{side}_knee" type="revolute">
    <parent link="{side}_thigh"/><child link="{side}_shin"/><origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="2.5" effort="100" velocity="20"/>
  </joint>
  <joint name="{side}_ankle" type="fixed">
    <parent link="{side}_shin"/><child link="{side}_foot"/><origin xyz="0 0 -0.4"/>
  </joint>
"""
OBJ = """# a tetrahedron
v 0 0 0
v 1 0 0
v 0 1 0
v 0 0 1
f 1 3 2
f 1 2 4
f 1 4 3
f 2 3 4
"""
TOML = """description = "test biped"
urdf = "robot.urdf"
root_joint = "free_flyer"
[contact]
model = "rigid_point_foot"
foot_frames = {{ left = "left_foot", right = "right_foot" }}
mu = 0.8
max_leg_force = 2000.0
"""


def write_robot(directory: Path, extra: str = "") -> Path:
    """A mini free-flyer biped in ``directory`` (``extra``: more torso visuals); returns its
    robot.toml."""
    directory.mkdir(parents=True, exist_ok=True)
    legs = "".join(LEG.format(side=side, y=y) for side, y in (("left", 0.1), ("right", -0.1)))
    (directory / "robot.urdf").write_text(URDF.format(legs=legs, extra=extra))
    (directory / "head.obj").write_text(OBJ)
    (directory / "robot.toml").write_text(TOML.format())
    return directory / "robot.toml"


def pinocchio_models(toml: Path):
    """(model, visual model) built here from the URDF, independently of the viewer code."""
    urdf = toml.parent / "robot.urdf"
    model, _, visual = pin.buildModelsFromUrdf(str(urdf), [str(urdf.parent)], pin.JointModelFreeFlyer())
    return model, visual


def make_log(toml: Path, n: int = 400, dt: float = 0.005) -> dict:
    """A synthetic multibody log: the base walks along x at 1 m/s while turning (yaw), bobbing and
    rolling a little; hips and knees swing; the feet alternate contacts with flights between."""
    from bid_wbc.log import LOG_FIELDS

    model, _ = pinocchio_models(toml)
    data = model.createData()
    t = np.arange(n) * dt
    log = {name: np.zeros((n,) + shape, dtype=dtype) for name, (shape, dtype, _) in LOG_FIELDS.items()}
    log["t"] = t
    q = np.zeros((n, model.nq))
    yaw, roll = 0.4 * t, 0.1 * np.sin(3 * t)
    for k in range(n):
        rot = pin.rpy.rpyToMatrix(roll[k], 0.05, yaw[k])
        q[k, :3] = [t[k], 0.1 * np.sin(2 * t[k]), 0.85 + 0.03 * np.sin(9 * t[k])]
        q[k, 3:7] = pin.Quaternion(rot).coeffs()        # x, y, z, w
        q[k, 7:] = [0.4 * np.sin(5 * t[k]), 0.6 + 0.3 * np.sin(5 * t[k]),
                    -0.4 * np.sin(5 * t[k]), 0.6 - 0.3 * np.sin(5 * t[k])]
    feet = [model.getFrameId("left_foot"), model.getFrameId("right_foot")]
    foot_pos = np.zeros((n, 2, 3))
    com = np.zeros((n, 3))
    for k in range(n):
        com[k] = pin.centerOfMass(model, data, q[k])
        pin.updateFramePlacements(model, data)
        for i, fid in enumerate(feet):
            foot_pos[k, i] = data.oMf[fid].translation
    phase = (t // 0.25).astype(int) % 4            # left stance, flight, right stance, flight
    contact = np.zeros((n, 2), dtype=np.int8)
    contact[phase == 0, 0] = 1
    contact[phase == 2, 1] = 1
    foot_force = np.zeros((n, 2, 3))
    for i in range(2):
        on = contact[:, i] == 1
        foot_force[on, i] = np.c_[40 * np.sin(7 * t[on]), 15 * np.cos(3 * t[on]), 300 + 150 * np.sin(11 * t[on])]
    log.update(
        com_pos=com, foot_pos=foot_pos, f_leg=foot_force.sum(axis=1),
        stance_leg=np.where(phase == 0, 0, np.where(phase == 2, 1, -1)).astype(np.int8),
        foot_targets=foot_pos + [0.3, 0.0, 0.0], joystick_pos=np.c_[t, np.zeros(n)], joystick_yaw=yaw,
        q=q, v=np.zeros((n, model.nv)), tau=np.zeros((n, model.nv - 6)), foot_contact=contact,
        foot_force=foot_force, com_td_target=com + [0.25, 0.0, 0.0], robot=np.array(str(toml)))
    log["com_td_target"][phase % 2 == 1] = np.nan   # no planned touch-down (e.g. before a plan)
    return log


# --------------------------------------------------------------------------- fixtures, helpers
@pytest.fixture(scope="module")
def toml(tmp_path_factory) -> Path:
    return write_robot(tmp_path_factory.mktemp("robots") / "mini_biped")


@pytest.fixture(scope="module")
def log(toml) -> dict:
    return make_log(toml)


@pytest.fixture(scope="module")
def mass(toml) -> float:
    model, _ = pinocchio_models(toml)
    return float(sum(inertia.mass for inertia in model.inertias))


def new_scene(toml, mass, **kwargs):
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    return window, Scene(vis, mass, gravity=G, robot=str(toml), **kwargs)


def expected_placements(toml: Path, q) -> dict[str, np.ndarray]:
    """Meshcat path -> 4x4 node transform (oMg with the mesh scale) of every visual geometry."""
    model, visual = pinocchio_models(toml)
    data, vdata = model.createData(), visual.createData()
    pin.forwardKinematics(model, data, np.asarray(q, float))
    pin.updateGeometryPlacements(model, data, visual, vdata)
    return {f"{ROOT}/robot/visuals/{g.name}": vdata.oMg[i].homogeneous @ np.diag([*g.meshScale, 1.0])
            for i, g in enumerate(visual.geometryObjects)}


def ticks(log) -> dict[str, int]:
    contact = log["foot_contact"]
    return {"left stance": int(np.flatnonzero(contact[:, 0])[20]),
            "right stance": int(np.flatnonzero(contact[:, 1])[20]),
            "flight": int(np.flatnonzero(contact.sum(axis=1) == 0)[20])}


def arrow_tip(window, key: str) -> np.ndarray:
    """World tip of arrow ``key`` from the transforms sent (arrow, head, cone length)."""
    head = window.transform(f"{ROOT}/{key}/head")
    return (window.transform(f"{ROOT}/{key}") @ head @ [0.0, STYLE.force_head_length, 0.0, 1.0])[:3]


def decode_commands(text: str) -> list[dict]:
    block = re.search(r'<script type="application/json" id="bid-commands">(.*?)</script>', text, re.S)
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(block.group(1))]


# --------------------------------------------------------------------------- the scene
@pytest.mark.parametrize("which", ["left stance", "right stance", "flight"])
@pytest.mark.parametrize("follow", [True, False])
def test_robot_geometry_is_placed_at_the_logged_q(toml, log, mass, which, follow):
    k = ticks(log)[which]
    window, scene = new_scene(toml, mass, follow=follow)
    scene.update(log_row(log, k))
    expected = expected_placements(toml, log["q"][k])
    assert len(expected) == 8
    com = log["com_pos"][k]
    offset = np.eye(4)
    if follow:
        offset[:3, 3] = [-com[0], -com[1], -DEFAULT_LOOK_HEIGHT]
    np.testing.assert_allclose(window.transform(ROOT), offset, atol=1e-12)
    objects = window.objects()
    for path, M in expected.items():
        assert path in objects, path
        np.testing.assert_allclose(window.transform(path), M, atol=1e-9)
        # the whole chain of transforms from the root: the robot moves with the followed scene
        chain = np.eye(4)
        parts = path.split("/")
        for depth in range(3, len(parts) + 1):
            chain = chain @ window.transform("/".join(parts[:depth]))
        np.testing.assert_allclose(chain, offset @ M, atol=1e-9)
    assert window.property(f"{ROOT}/robot", "visible") is True
    # the URDF's legs replace the point mass's: no leg cylinders, no foot spheres
    assert not [p for p in objects if p.startswith((f"{ROOT}/legs", f"{ROOT}/feet"))]
    assert objects[f"{ROOT}/com"]["object"]["geometries"][0]["radius"] == STYLE.com_radius_multibody
    np.testing.assert_allclose(window.transform(f"{ROOT}/com")[:3, 3], com, atol=1e-12)


def test_robot_geometry_objects_come_from_the_urdf(toml, log, mass):
    window, scene = new_scene(toml, mass)
    scene.setup()
    objects = window.objects()
    torso = objects[f"{ROOT}/robot/visuals/torso_0"]["object"]
    assert torso["geometries"][0]["type"] == "BoxGeometry"
    assert [torso["geometries"][0][a] for a in ("width", "height", "depth")] == pytest.approx([0.2, 0.3, 0.3])
    assert torso["materials"][0]["color"] == int(0.1 * 255) * 65536 + int(0.8 * 255) * 256 + int(0.1 * 255)
    head = objects[f"{ROOT}/robot/visuals/torso_1"]["object"]["geometries"][0]
    assert head["type"] == "_meshfile" and head["format"] == "obj" and "v 0 0 1" in head["data"]
    assert objects[f"{ROOT}/robot/visuals/left_thigh_0"]["object"]["geometries"][0]["type"] == "CylinderGeometry"


@pytest.mark.parametrize("which", ["left stance", "right stance", "flight"])
def test_force_arrows_at_the_feet_and_the_com(toml, log, mass, which):
    k = ticks(log)[which]
    window, scene = new_scene(toml, mass, follow=False)
    scene.update(log_row(log, k))
    scale = 1.0 / (mass * G)              # documented: 1 m per body weight
    for i, leg in enumerate(("left", "right")):
        force, foot = log["foot_force"][k, i], log["foot_pos"][k, i]
        key = f"foot_force/{leg}"
        if np.linalg.norm(force) == 0:
            assert window.property(f"{ROOT}/{key}", "visible") is False
            continue
        assert window.property(f"{ROOT}/{key}", "visible") is True
        M = window.transform(f"{ROOT}/{key}")
        np.testing.assert_allclose(M[:3, 3], foot, atol=1e-12)
        np.testing.assert_allclose(M[:3, 1], force / np.linalg.norm(force), atol=1e-9)
        np.testing.assert_allclose(arrow_tip(window, key), foot + force * scale, atol=1e-9)
    total = log["foot_force"][k].sum(axis=0)   # the measured ground force on the robot
    assert window.property(f"{ROOT}/force", "visible") is bool(np.any(total != 0))
    if np.any(total != 0):
        np.testing.assert_allclose(arrow_tip(window, "force"), log["com_pos"][k] + total * scale, atol=1e-9)
    assert (which == "flight") == (window.property(f"{ROOT}/force", "visible") is False)
    colors = window.objects()
    assert colors[f"{ROOT}/foot_force/left/shaft/body"]["object"]["materials"][0]["color"] == STYLE.foot_force


def test_touchdown_target_marker(toml, log, mass):
    window, scene = new_scene(toml, mass, follow=False)
    shown = np.flatnonzero(np.all(np.isfinite(log["com_td_target"]), axis=1))
    hidden = np.flatnonzero(~np.all(np.isfinite(log["com_td_target"]), axis=1))
    scene.update(log_row(log, int(shown[5])))
    assert window.property(f"{ROOT}/td_target", "visible") is True
    np.testing.assert_allclose(window.transform(f"{ROOT}/td_target")[:3, 3], log["com_td_target"][shown[5]])
    scene.update(log_row(log, int(hidden[5])))
    assert window.property(f"{ROOT}/td_target", "visible") is False
    # the point-mass scene draws it too (and ignores q: its massless legs are drawn)
    window, scene = new_scene(toml, mass, follow=False)
    scene = Scene(scene.vis, mass)
    row = log_row(log, int(shown[7]))
    scene.update(row)
    np.testing.assert_allclose(window.transform(f"{ROOT}/td_target")[:3, 3], row["com_td_target"])
    assert f"{ROOT}/legs/left/stance" in window.objects()
    assert not [p for p in window.objects() if p.startswith(f"{ROOT}/robot")]


def test_live_updates_send_only_what_changed(toml, log, mass):
    window, scene = new_scene(toml, mass)
    scene.update(log_row(log, 10))
    window.clear_commands()
    scene.update(log_row(log, 10))
    assert window.commands == []
    scene.update(log_row(log, 11))
    paths = {c["path"] for c in window.commands}
    assert f"{ROOT}/robot/visuals/left_shin_0" in paths and f"{ROOT}/ground" not in paths


def test_bad_configuration_hides_the_robot_or_is_an_error(toml, log, mass):
    window, scene = new_scene(toml, mass)
    row = log_row(log, 3)
    scene.update(dict(row, q=np.zeros_like(row["q"])))       # zero quaternion: not a pose
    assert window.property(f"{ROOT}/robot", "visible") is False
    scene.update(row)
    assert window.property(f"{ROOT}/robot", "visible") is True
    from bid_wbc.errors import ConfigError
    with pytest.raises(ConfigError, match="q.shape"):
        scene.update(dict(row, q=row["q"][:-1]))
    with pytest.raises(LogFormatError, match="'q'"):
        scene.update({key: value for key, value in row.items() if key != "q"})


# --------------------------------------------------------------------------- live view, replay
def test_live_view_draws_the_robot_named_in_the_constructor_or_the_rows(toml, log, mass):
    for robot, extra in ((str(toml), {}), (None, {"robot": log["robot"]})):
        window = RecordingWindow()
        vis = meshcat.Visualizer(window=window)
        view = LiveView(vis, mass, dt=0.005, fps=1000.0, robot=robot, clock=lambda: 0.0, sleep=lambda s: None)
        for k in range(0, 60, 3):
            view.on_tick({**log_row(log, k), **extra})
        assert view.scene.multibody and view.frames_drawn == 20
        for path, M in expected_placements(toml, log["q"][57]).items():
            np.testing.assert_allclose(window.transform(path), M, atol=1e-9)
    # rows without q: the point mass as before, whatever robot was given
    window = RecordingWindow()
    view = LiveView(meshcat.Visualizer(window=window), mass, dt=0.005, realtime=False, robot=str(toml))
    view.on_tick({key: value for key, value in log_row(log, 0).items() if key != "q"})
    assert not view.scene.multibody and f"{ROOT}/legs/left/stance" in window.objects()
    # rows with q and no robot anywhere: a clear error
    view = LiveView(meshcat.Visualizer(window=RecordingWindow()), mass, dt=0.005, realtime=False)
    with pytest.raises(LogFormatError, match="robot"):
        view.on_tick(log_row(log, 0))


def test_replay_draws_the_robot_of_the_log(toml, log, mass):
    window = RecordingWindow()
    frames = replay(log, meshcat.Visualizer(window=window), mass, realtime=False, fps=30)
    indices = frame_indices(log["t"], 30)
    assert frames == len(indices)
    for path, M in expected_placements(toml, log["q"][indices[-1]]).items():
        np.testing.assert_allclose(window.transform(path), M, atol=1e-9)


# --------------------------------------------------------------------------- recordings
def test_animation_frames_place_the_robot(toml, log, mass):
    fps = 30
    _, _, animation = record(log, mass, fps, compress=False)
    indices = frame_indices(log["t"], fps)
    clips = {path.lower(): clip for path, clip in animation.clips.items()}
    for name in ("left_shin_0", "right_foot_0", "torso_1"):
        clip = clips[f"{ROOT}/robot/visuals/{name}"]
        assert clip.tracks["position"].frames == list(range(len(indices)))
        expected = [expected_placements(toml, log["q"][k])[f"{ROOT}/robot/visuals/{name}"] for k in indices]
        scale = 0.1 if name == "torso_1" else 1.0
        np.testing.assert_allclose(np.array(clip.tracks["position"].values), [M[:3, 3] for M in expected], atol=1e-9)
        for quat, M in zip(clip.tracks["quaternion"].values, expected):
            R = pin.Quaternion(np.array(quat)).toRotationMatrix()   # meshcat: (x, y, z, w)
            np.testing.assert_allclose(R * scale, M[:3, :3], atol=1e-9)
        if name == "torso_1":
            assert clip.tracks["scale"].values[0] == pytest.approx([0.1] * 3)
        else:
            assert "scale" not in clip.tracks
    feet = clips[f"{ROOT}/foot_force/left"]
    visible = feet.tracks["visible"].values
    assert visible == list(np.linalg.norm(log["foot_force"][indices, 0], axis=1) > 0)


def test_html_recording_has_the_robot_and_is_self_contained(toml, log, mass, tmp_path):
    path = write_html(log, tmp_path / "run.html", mass, fps=30)
    text = path.read_text(encoding="utf-8")
    parser, commands = decode_recording(text)
    objects = {c["path"]: c for c in commands if c["type"] == "set_object"}
    robot_paths = set(expected_placements(toml, log["q"][0]))
    assert robot_paths <= set(objects)
    head = objects[f"{ROOT}/robot/visuals/torso_1"]["object"]["geometries"][0]
    assert head["format"] == "obj" and "f 2 3 4" in head["data"]          # the mesh is embedded
    animated = {a["path"] for c in commands if c["type"] == "set_animation" for a in c["animations"]}
    assert robot_paths <= animated
    # nothing loaded from anywhere (same checks as the point-mass recording)
    assert [t for t, a in parser.tags if t == "script" and "src" in a] == []
    assert [t for t, _ in parser.tags if t in ("link", "iframe", "img", "object", "embed")] == []
    assert parser.refs == []
    assert not re.search(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", text, re.I)
    assert not re.search(r"""@import|url\(\s*["']?(?:https?:)?//""", text, re.I)
    assert "package://" not in text and str(toml.parent) not in text


# --------------------------------------------------------------------------- log checks, CLI
def test_validate_log_checks_the_multibody_fields(toml, log):
    assert validate_log(log) == len(log["t"])
    with pytest.raises(LogFormatError, match=r"log\['q'\].shape.*\(N, 11\)"):
        validate_log(dict(log, q=log["q"][:, :-1]))
    with pytest.raises(LogFormatError, match=r"log\['v'\].shape"):
        validate_log(dict(log, v=log["v"][:, :3]))
    with pytest.raises(LogFormatError, match=r"log\['foot_force'\].shape"):
        validate_log(dict(log, foot_force=log["foot_force"][:, :, :2]))
    with pytest.raises(LogFormatError, match=r"log\['foot_contact'\].shape"):
        validate_log(dict(log, foot_contact=log["foot_contact"][:, :1]))
    bad = log["q"].copy()
    bad[5, 8] = np.nan
    with pytest.raises(LogFormatError, match="finite"):
        validate_log(dict(log, q=bad))
    with pytest.raises(LogFormatError, match=r"log\['robot'\] = 'no_such_robot': cannot load"):
        validate_log(dict(log, robot=np.array("no_such_robot")))
    with pytest.raises(LogFormatError, match=r"log\['robot'\]"):
        validate_log({key: value for key, value in log.items() if key != "robot"})
    # an override replaces a bad entry; a point-mass log (no q) needs no robot
    assert validate_log(dict(log, robot=np.array("no_such_robot")), robot=str(toml)) == len(log["t"])
    point_mass = {key: value for key, value in log.items() if key not in ("q", "robot")}
    assert validate_log(point_mass) == len(log["t"])


def test_view_takes_the_robot_from_the_log_and_robot_overrides_it(toml, log, tmp_path):
    np.savez(tmp_path / "log.npz", **log)
    assert load_log(tmp_path / "log.npz")["robot"][()] == str(toml)
    extra = '\n    <visual><origin xyz="0 0 0.6"/><geometry><sphere radius="0.05"/></geometry></visual>'
    other = write_robot(tmp_path / "other_biped", extra=extra)

    html = tmp_path / "log.html"
    assert main(["view", str(tmp_path / "log.npz"), "--html", str(html)]) == 0
    objects = {c["path"] for c in decode_commands(html.read_text()) if c["type"] == "set_object"}
    assert f"{ROOT}/robot/visuals/torso_1" in objects and f"{ROOT}/robot/visuals/torso_2" not in objects
    assert f"{ROOT}/legs/left/stance" not in objects

    assert main(["view", str(tmp_path / "log.npz"), "--html", str(html), "--robot", str(other)]) == 0
    commands = decode_commands(html.read_text())
    objects = {c["path"]: c for c in commands if c["type"] == "set_object"}
    assert objects[f"{ROOT}/robot/visuals/torso_2"]["object"]["geometries"][0]["type"] == "SphereGeometry"


def one_line_error(capsys, argv, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bid-wbc: error: "), err
    for needle in needles:
        assert needle in err, err


def test_view_errors_are_one_line(toml, log, tmp_path, capsys):
    out = str(tmp_path / "x.html")
    np.savez(tmp_path / "log.npz", **log)
    one_line_error(capsys, ["view", str(tmp_path / "log.npz"), "--html", out, "--robot", "no_such_robot"],
                   "--robot", "no_such_robot")
    np.savez(tmp_path / "unknown.npz", **dict(log, robot=np.array("no_such_robot")))
    one_line_error(capsys, ["view", str(tmp_path / "unknown.npz"), "--html", out], "log['robot']", "no_such_robot")
    np.savez(tmp_path / "narrow.npz", **dict(log, q=log["q"][:, :9]))
    one_line_error(capsys, ["view", str(tmp_path / "narrow.npz"), "--html", out], "log['q'].shape", "11")
    assert not Path(out).exists()


# --------------------------------------------------------------------------- a real browser
def test_browser_shows_the_torso_where_the_camera_sees_it(toml, log, mass, tmp_path):
    """Headless Chromium draws the recording's URDF torso (green box) where an independent
    pinhole projection of Pinocchio's torso placement puts it (flight frame: no arrows)."""
    from test_browser import HEIGHT, WIDTH, pixels, project

    from bid_wbc.viz import DEFAULT_CAMERA
    from bid_wbc.viz.browser import find_chromium, screenshot

    chromium = find_chromium()
    if chromium is None:
        pytest.skip("no Chromium installed (apt-get install -y chromium)")
    fps = 30
    indices = frame_indices(log["t"], fps)
    flight = log["foot_contact"][indices].sum(axis=1) == 0
    frame = next(i for i in range(1, len(indices) - 1) if flight[i - 1] and flight[i] and flight[i + 1])
    k = int(indices[frame])
    html = write_html(log, tmp_path / "run.html", mass, fps=fps)
    image = pixels(screenshot(html, tmp_path / "run.png", time=frame / fps + 1e-4, size=(WIDTH, HEIGHT),
                              chromium=chromium))
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    green = (g > 80) & (g > r + 50) & (g > b + 50)
    rows, cols = np.nonzero(green)
    assert len(rows) > 300
    com = log["com_pos"][k]
    offset = np.array([com[0], com[1], DEFAULT_LOOK_HEIGHT])
    torso = expected_placements(toml, log["q"][k])[f"{ROOT}/robot/visuals/torso_0"][:3, 3]
    col, row = project(torso - offset, DEFAULT_CAMERA)
    assert abs(cols.mean() - col) < 12 and abs(rows.mean() - row) < 12
