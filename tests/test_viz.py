"""bid_wbc.viz without a browser: scene content from the commands sent to meshcat, the HTML
recording, the loopback-only server, live throttling, replay and URDF robots.

Expected values are computed here from the log arrays (not from the scene code): the CoM node's
translation is com_pos[k], the leg cylinder's scaled y axis is foot - CoM, the arrow's tip is
CoM + f_leg / (m g), ...
"""
from __future__ import annotations

import base64
import json
import os
import re
import socket
import urllib.request
from html.parser import HTMLParser
from pathlib import Path

import meshcat
import numpy as np
import pytest
import umsgpack
from meshcat.animation import Animation

from bid_wbc.viz import (DEFAULT_LOOK_HEIGHT, LiveView, LogFormatError, RecordingWindow, Scene, Style,
                         frame_indices, load_log, log_row, record, replay, start_server, stop_server,
                         write_html)
from bid_wbc.errors import ConfigError
from bid_wbc.viz.server import server_pid
from conftest import cached_run

MASS = 50.0
G = 9.81
ROOT = "/meshcat/bid"
STYLE = Style()


def make_log(duration: float = 2.0) -> dict:
    """The log the tests draw: a real closed-loop run (QP pipeline) with the planned CoM path."""
    return cached_run("qp", duration, 2.0, 0.0, 0.0, record_plan=True).log


@pytest.fixture(scope="module")
def log():
    return make_log(2.0)


def new_scene(**kwargs):
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    scene = Scene(vis, MASS, gravity=G, **kwargs)
    return window, scene


def ticks_to_check(log):
    stance = log["stance_leg"]
    force = np.linalg.norm(log["f_leg"], axis=1)
    flight = int(np.flatnonzero(stance < 0)[10])
    left = int(np.flatnonzero((stance == 0) & (force > 2 * MASS * G))[0])
    right = int(np.flatnonzero((stance == 1) & (force > 2 * MASS * G))[0])
    early = int(np.flatnonzero((stance >= 0) & (force > 0) & (force < 0.1 * MASS * G))[0])   # short arrow
    return {"flight": flight, "left stance": left, "right stance": right, "early stance": early}


# --------------------------------------------------------------------------- scene content
def test_log_has_the_physics_the_tests_rely_on(log):
    stance = log["stance_leg"]
    assert set(np.unique(stance)) == {-1, 0, 1}
    # flights are ballistic: a_z = -g where no leg force acts
    flight = (stance[:-1] < 0) & (stance[1:] < 0)
    acc = np.diff(log["com_vel"], axis=0) / np.diff(log["t"])[:, None]
    np.testing.assert_allclose(acc[flight], np.tile([0, 0, -G], (flight.sum(), 1)), atol=1e-9)
    # legs alternate
    starts = stance[np.flatnonzero(np.diff(stance) != 0) + 1]
    legs = starts[starts >= 0]
    assert np.all(legs[1:] != legs[:-1])


@pytest.mark.parametrize("which", ["flight", "left stance", "right stance", "early stance"])
def test_scene_places_every_node_from_the_log_row(log, which):
    k = ticks_to_check(log)[which]
    window, scene = new_scene()
    scene.update(log_row(log, k))
    T = window.transform
    com = log["com_pos"][k]

    # followed view: the root moves the world so the CoM's xy (at the look height) is the origin
    np.testing.assert_allclose(T(ROOT)[:3, 3], [-com[0], -com[1], -DEFAULT_LOOK_HEIGHT], atol=1e-12)
    np.testing.assert_allclose(T(ROOT)[:3, :3], np.eye(3), atol=1e-12)

    np.testing.assert_allclose(T(f"{ROOT}/com")[:3, 3], com, atol=1e-12)
    np.testing.assert_allclose(T(f"{ROOT}/com")[:3, :3], np.eye(3), atol=1e-12)
    for i, leg in enumerate(("left", "right")):
        foot = log["foot_pos"][k, i]
        np.testing.assert_allclose(T(f"{ROOT}/feet/{leg}")[:3, 3], foot, atol=1e-12)
        # leg: a unit y-cylinder from the CoM; its scaled y axis is the vector CoM -> foot
        M = T(f"{ROOT}/legs/{leg}")
        np.testing.assert_allclose(M[:3, 3], com, atol=1e-12)
        np.testing.assert_allclose(M[:3, 1], foot - com, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(M[:3, [0, 2]], axis=0), [1, 1], atol=1e-9)
        np.testing.assert_allclose(M[:3, [0, 2]].T @ (foot - com), [0, 0], atol=1e-9)
        stance = log["stance_leg"][k] == i
        assert window.property(f"{ROOT}/legs/{leg}/stance", "visible") is bool(stance)
        assert window.property(f"{ROOT}/legs/{leg}/swing", "visible") is (not stance)

    # force arrow: origin at the CoM, tip at CoM + f_leg / (m g) (1 m per body weight)
    f_leg = log["f_leg"][k]
    visible = window.property(f"{ROOT}/force", "visible")
    if which == "flight":
        assert np.all(f_leg == 0) and visible is False
    else:
        assert visible is True
        M_force = T(f"{ROOT}/force")
        np.testing.assert_allclose(M_force[:3, 3], com, atol=1e-12)
        np.testing.assert_allclose(M_force[:3, 1], f_leg / np.linalg.norm(f_leg), atol=1e-9)
        tip_local = T(f"{ROOT}/force/head") @ np.array([0, STYLE.force_head_length, 0, 1])
        np.testing.assert_allclose((M_force @ tip_local)[:3], com + f_leg / (MASS * G), atol=1e-9)
        shaft = T(f"{ROOT}/force/shaft")[1, 1]
        head_base = T(f"{ROOT}/force/head")[:3, 3]
        np.testing.assert_allclose(head_base, [0, shaft, 0], atol=1e-12)

    for j, name in enumerate(("next", "second")):
        np.testing.assert_allclose(T(f"{ROOT}/targets/{name}")[:3, 3], log["foot_targets"][k, j], atol=1e-12)

    # planned CoM path: a chain of segments through (a subset, in order, of) the points of com_plan
    plan = log["com_plan"][k]
    plan = plan[np.r_[True, np.linalg.norm(np.diff(plan, axis=0), axis=1) > 0]]   # phases share end points
    starts, ends = [], []
    for j in range(STYLE.plan_points - 1):
        path = f"{ROOT}/plan/s{j:02d}"
        if window.property(path, "visible") is False:
            continue
        M = T(path)
        starts.append(M[:3, 3])
        ends.append(M[:3, 3] + M[:3, 1])
    np.testing.assert_allclose(np.array(starts[1:]), np.array(ends[:-1]), atol=1e-9)   # connected
    drawn = np.array(starts + ends[-1:])
    assert len(drawn) == min(len(plan), STYLE.plan_points)
    nearest = [int(np.argmin(np.linalg.norm(plan - p, axis=1))) for p in drawn]
    np.testing.assert_allclose(drawn, plan[nearest], atol=1e-9)
    assert nearest[0] == 0 and nearest[-1] == len(plan) - 1 and np.all(np.diff(nearest) > 0)

    # joystick heading marker: at the nominal position, pointing along the nominal yaw
    M = T(f"{ROOT}/joystick/heading")
    yaw = log["joystick_yaw"][k]
    np.testing.assert_allclose(M[:2, 3], log["joystick_pos"][k], atol=1e-12)
    np.testing.assert_allclose(M[:3, :3] @ [0, 1, 0], [np.cos(yaw), np.sin(yaw), 0], atol=1e-12)


def test_scene_objects_colours_and_static_parts(log):
    window, scene = new_scene()
    scene.setup(bounds=(-5, 30, -5, 5), nominal_path=log["joystick_pos"][::50])
    objects = window.objects()

    def color(path):
        return objects[path]["object"]["materials"][0]["color"]

    expected = {"ground": STYLE.ground, "com": STYLE.com, "feet/left": STYLE.foot,
                "legs/left/stance": STYLE.leg_stance, "legs/left/swing": STYLE.leg,
                "force/shaft/body": STYLE.force, "targets/next/disc": STYLE.target_next,
                "targets/second/disc": STYLE.target_second, "plan/s00/body": STYLE.plan,
                "joystick/path": STYLE.joystick_path}
    for key, value in expected.items():
        assert color(f"{ROOT}/{key}") == value, key
    assert len(set(expected.values()) - {STYLE.leg, STYLE.foot}) == len(expected) - 2   # distinct
    assert objects[f"{ROOT}/ground"]["object"]["materials"][0]["type"] == "MeshBasicMaterial"
    # cylinders are thin (WebGL lines are 1 px wide): legs and plan are meshes, not lines
    assert objects[f"{ROOT}/legs/right/stance"]["object"]["geometries"][0]["type"] == "CylinderGeometry"
    # ground top at z = 0 and covering the bounds
    box = objects[f"{ROOT}/ground"]["object"]["geometries"][0]
    M = window.transform(f"{ROOT}/ground")
    assert M[2, 3] + box["depth"] / 2 == pytest.approx(0.0)
    assert M[0, 3] - box["width"] / 2 <= -5 and M[0, 3] + box["width"] / 2 >= 30
    # meshcat's own grid and axes are hidden (they would not follow the robot)
    assert window.property("/Grid", "visible") is False
    assert window.property("/Axes", "visible") is False


def test_scene_without_plan_hides_it(log):
    window, scene = new_scene()
    row = log_row(log, 100)
    del row["com_plan"]
    scene.update(row)
    assert window.property(f"{ROOT}/plan", "visible") is False


def test_live_updates_send_only_what_changed(log):
    window, scene = new_scene()
    scene.update(log_row(log, 10))
    window.clear_commands()
    scene.update(log_row(log, 10))
    assert window.commands == []
    scene.update(log_row(log, 11))
    paths = {c["path"] for c in window.commands}
    assert f"{ROOT}/com" in paths and f"{ROOT}/ground" not in paths


def test_force_scale_is_configurable(log):
    k = ticks_to_check(log)["left stance"]
    window, scene = new_scene(force_scale=0.001, follow=False)
    scene.update(log_row(log, k))
    tip = window.transform(f"{ROOT}/force") @ window.transform(f"{ROOT}/force/head") @ [0, STYLE.force_head_length, 0, 1]
    np.testing.assert_allclose(tip[:3], log["com_pos"][k] + 0.001 * log["f_leg"][k], atol=1e-9)
    np.testing.assert_allclose(window.transform(ROOT), np.eye(4))


# --------------------------------------------------------------------------- animation / HTML
def track(animation: Animation, path: str, name: str):
    clip = [c for p, c in animation.clips.items() if p.lower() == path][0]
    return clip.tracks[name]


def test_animation_frames_follow_the_log(log):
    fps = 30
    _, scene, animation = record(log, MASS, fps, compress=False)
    indices = frame_indices(log["t"], fps)
    com = track(animation, f"{ROOT}/com", "position")
    assert com.frames == list(range(len(indices)))
    np.testing.assert_allclose(np.array(com.values), log["com_pos"][indices], atol=1e-12)
    leg = track(animation, f"{ROOT}/legs/left", "scale")
    lengths = np.linalg.norm(log["foot_pos"][indices, 0] - log["com_pos"][indices], axis=1)
    np.testing.assert_allclose(np.array(leg.values)[:, 1], lengths, atol=1e-12)
    stance = track(animation, f"{ROOT}/legs/right/stance", "visible")
    assert stance.values == list(log["stance_leg"][indices] == 1)
    target = track(animation, f"{ROOT}/targets/next", "position")
    np.testing.assert_allclose(np.array(target.values), log["foot_targets"][indices, 0], atol=1e-12)


def test_track_compression_is_lossless(log):
    fps = 30
    _, _, full = record(log, MASS, fps, compress=False)
    _, _, small = record(log, MASS, fps, compress=True)
    n_full = n_small = 0
    for path, clip in full.clips.items():
        for name, track_full in clip.tracks.items():
            track_small = small.clips[path].tracks[name]
            n_full, n_small = n_full + len(track_full.frames), n_small + len(track_small.frames)
            values = np.array(track_full.values, dtype=float).reshape(len(track_full.frames), -1)
            kept = np.array(track_small.values, dtype=float).reshape(len(track_small.frames), -1)
            if track_full.jstype == "boolean":   # step interpolation: value of the last key <= frame
                pos = np.searchsorted(track_small.frames, track_full.frames, side="right") - 1
                np.testing.assert_array_equal(kept[pos], values)
            else:
                for c in range(values.shape[1]):
                    np.testing.assert_allclose(np.interp(track_full.frames, track_small.frames, kept[:, c]),
                                               values[:, c], atol=1e-12)
    assert n_small < 0.8 * n_full


class _RefCollector(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.refs, self.blocks = [], [], {}
        self._block = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append((tag, attrs))
        for key in ("src", "href", "srcset", "data", "action"):
            if attrs.get(key):
                self.refs.append((tag, key, attrs[key]))
        self._block = attrs.get("id") if tag == "script" else None
        if self._block:
            self.blocks[self._block] = ""

    def handle_data(self, data):
        if self._block:
            self.blocks[self._block] += data

    def handle_endtag(self, tag):
        self._block = None


def decode_recording(text: str):
    parser = _RefCollector()
    parser.feed(text)
    commands = [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(parser.blocks["bid-commands"])]
    return parser, commands


def com_track_keys(commands):
    animation = [c for c in commands if c["type"] == "set_animation"]
    assert len(animation) == 1
    clip = [a["clip"] for a in animation[0]["animations"] if a["path"] == f"{ROOT}/com"][0]
    keys = [t for t in clip["tracks"] if t["name"] == ".position"][0]["keys"]
    return clip["fps"], keys


@pytest.mark.parametrize("duration", [2.0, 12.0])
def test_html_recording_is_self_contained_and_covers_the_run(tmp_path, duration):
    log = make_log(duration)
    fps = 30
    path = write_html(log, tmp_path / "run.html", MASS, fps=fps)
    text = path.read_text(encoding="utf-8")
    parser, commands = decode_recording(text)

    # nothing loaded from anywhere: no <script src>, no <link>, no URL attributes at all
    assert [t for t, a in parser.tags if t == "script" and "src" in a] == []
    assert [t for t, _ in parser.tags if t in ("link", "iframe", "img", "object", "embed")] == []
    assert parser.refs == []
    assert not re.search(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", text, re.I)
    assert not re.search(r"""@import|url\(\s*["']?(?:https?:)?//""", text, re.I)
    assert "MeshCat.Viewer" in text

    # animation frames for the whole run
    clip_fps, keys = com_track_keys(commands)
    run = log["t"][-1] - log["t"][0]
    assert clip_fps == fps
    assert abs(len(keys) - run * fps) <= 1
    assert keys[-1]["time"] == len(keys) - 1
    indices = frame_indices(log["t"], fps)
    np.testing.assert_allclose([k["value"] for k in keys], log["com_pos"][indices], atol=1e-5)  # float32
    assert path.stat().st_size < 6e6


def test_html_recording_with_a_urdf_robot(tmp_path):
    urdf = write_two_link_urdf(tmp_path)
    from bid_wbc.viz import UrdfRobot
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    robot = UrdfRobot(vis, urdf)
    animation = Animation(default_framerate=10)
    for i, angle in enumerate(np.linspace(0, np.pi / 2, 5)):
        with animation.at_frame(vis, i) as frame:
            robot.display(np.array([angle]), frame=frame)
    vis.set_animation(animation)
    html_path = tmp_path / "robot.html"
    html_path.write_text(vis.static_html(), encoding="utf-8")
    _, commands = decode_recording(html_path.read_text(encoding="utf-8"))
    animated = {a["path"] for c in commands if c["type"] == "set_animation" for a in c["animations"]}
    assert set(robot.geometry_paths()) <= animated
    # the arm box centre (0.5 m along the arm) swings from +x to +y about the z joint at 0.1 m
    arm = [p for p in robot.geometry_paths() if "arm" in p][0]
    clip = [a["clip"] for c in commands if c["type"] == "set_animation" for a in c["animations"] if a["path"] == arm][0]
    positions = [t for t in clip["tracks"] if t["name"] == ".position"][0]["keys"]
    np.testing.assert_allclose(positions[0]["value"], [0.5, 0, 0.1], atol=1e-6)
    np.testing.assert_allclose(positions[-1]["value"], [0, 0.5, 0.1], atol=1e-6)


# --------------------------------------------------------------------------- URDF robots
def write_two_link_urdf(directory: Path) -> Path:
    path = directory / "two_link.urdf"
    path.write_text("""<?xml version="1.0"?>
<robot name="two_link">
  <link name="base">
    <inertial><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.05"/><geometry><box size="0.2 0.2 0.1"/></geometry></visual>
  </link>
  <link name="arm">
    <inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.5 0 0"/><geometry><box size="1.0 0.05 0.05"/></geometry></visual>
  </link>
  <joint name="hinge" type="revolute">
    <parent link="base"/><child link="arm"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="10" velocity="10"/>
  </joint>
</robot>
""")
    return path


def test_urdf_robot_geometry_appears_and_moves(tmp_path):
    from bid_wbc.viz import UrdfRobot
    from bid_wbc.viz import set_camera_position
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    robot = UrdfRobot(vis, write_two_link_urdf(tmp_path), name="robot")
    paths = robot.geometry_paths()
    assert len(paths) == 2 and all(p.startswith("/meshcat/robot/visuals/") for p in paths)
    objects = window.objects()
    for p in paths:
        assert objects[p]["object"]["geometries"][0]["type"] == "BoxGeometry"
    arm = [p for p in paths if "arm" in p][0]
    robot.display(np.array([np.pi / 2]))
    M = window.transform(arm)
    np.testing.assert_allclose(M[:3, 3], [0, 0.5, 0.1], atol=1e-12)
    np.testing.assert_allclose(M[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    set_camera_position(vis, [1.0, -2.0, 3.0])
    assert window.property("/Cameras/default/rotated/<object>", "position") == [1.0, 3.0, 2.0]
    with pytest.raises(ConfigError, match="q.shape"):
        robot.display(np.zeros(3))


# --------------------------------------------------------------------------- log files
def test_load_log_roundtrip_and_errors(tmp_path, log):
    path = tmp_path / "log.npz"
    np.savez(path, **log)
    loaded = load_log(path)
    assert set(loaded) == set(log)
    for key in log:
        np.testing.assert_array_equal(loaded[key], log[key])
    broken = dict(log)
    del broken["foot_pos"]
    np.savez(tmp_path / "broken.npz", **broken)
    with pytest.raises(LogFormatError, match="foot_pos"):
        load_log(tmp_path / "broken.npz")
    bad = dict(log, com_pos=log["com_pos"][:, :2])
    np.savez(tmp_path / "bad.npz", **bad)
    with pytest.raises(LogFormatError, match="com_pos"):
        load_log(tmp_path / "bad.npz")
    with pytest.raises(LogFormatError):
        load_log(tmp_path / "missing.npz")


def test_frame_indices():
    t = np.arange(12001) * 1e-3
    idx = frame_indices(t, 30)
    assert len(idx) == 361
    np.testing.assert_allclose(t[idx], np.arange(361) / 30, atol=0.5e-3)
    assert idx[0] == 0 and idx[-1] == 12000


# --------------------------------------------------------------------------- live and replay
class FakeClock:
    """Wall clock that advances only by sleeping (and by ``cost`` per call to emulate work)."""

    def __init__(self):
        self.now, self.slept = 100.0, 0.0

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        assert seconds >= 0
        self.now += seconds
        self.slept += seconds


def test_live_view_redraws_at_fps_and_keeps_real_time(log):
    clock = FakeClock()
    window = RecordingWindow()
    view = LiveView(meshcat.Visualizer(window=window), MASS, 1e-3, realtime=True, fps=30,
                    clock=clock, sleep=clock.sleep)
    for k in range(len(log["t"])):
        view.on_tick(log_row(log, k))
    duration = log["t"][-1] - log["t"][0]
    assert view.ticks == len(log["t"])
    assert view.frames_drawn == int(np.floor(duration * 30 + 1e-9)) + 1
    # the last frame was drawn no earlier (in wall time) than its simulated time
    last_frame_time = (view.frames_drawn - 1) / 30
    assert clock.slept == pytest.approx(last_frame_time, abs=2e-3)
    np.testing.assert_allclose(window.transform(f"{ROOT}/com")[:3, 3],
                               log["com_pos"][int(round(last_frame_time / 1e-3))], atol=1e-12)
    assert f"{ROOT}/joystick/path" in window.objects()


def test_live_view_not_realtime_throttles_on_wall_clock(log):
    clock = FakeClock()
    view = LiveView(meshcat.Visualizer(window=RecordingWindow()), MASS, 1e-3, realtime=False, fps=50,
                    clock=clock, sleep=clock.sleep)
    for k in range(500):
        view.on_tick(log_row(log, k))
        clock.now += 1e-4            # the loop runs 10x faster than real time
    assert clock.slept == 0.0
    assert view.frames_drawn == pytest.approx(500 * 1e-4 * 50, abs=1.5)


def test_wait_for_a_browser_before_the_first_frame(log):
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    view = LiveView(vis, MASS, 1e-3, realtime=False, wait=True)
    for k in range(3):
        view.on_tick(log_row(log, k))
    assert window.waits == 1
    np.testing.assert_allclose(window.transform(f"{ROOT}/com")[:3, 3], log["com_pos"][0])
    window = RecordingWindow()
    replay(log, meshcat.Visualizer(window=window), MASS, realtime=False, wait=True)
    assert window.waits == 1


def test_bad_parameters_raise_config_errors(log):
    vis = meshcat.Visualizer(window=RecordingWindow())
    for call, field in [(lambda: Scene(vis, -1.0), "mass"), (lambda: LiveView(vis, MASS, 0.0), "dt"),
                        (lambda: LiveView(vis, MASS, 1e-3, fps=0), "fps"),
                        (lambda: replay(log, vis, MASS, speed=0), "speed"),
                        (lambda: frame_indices(log["t"], -30), "fps")]:
        with pytest.raises(ConfigError, match=field):
            call()
    row = log_row(log, 0)
    del row["foot_pos"]
    with pytest.raises(LogFormatError, match="foot_pos"):
        Scene(vis, MASS).update(row)


def test_replay_draws_every_frame_in_real_time(log):
    clock = FakeClock()
    window = RecordingWindow()
    n = replay(log, meshcat.Visualizer(window=window), MASS, realtime=True, clock=clock, sleep=clock.sleep)
    indices = frame_indices(log["t"], 30)
    assert n == len(indices)
    assert clock.slept == pytest.approx(log["t"][indices[-1]] - log["t"][0], abs=1e-9)
    np.testing.assert_allclose(window.transform(f"{ROOT}/com")[:3, 3], log["com_pos"][indices[-1]], atol=1e-12)


# --------------------------------------------------------------------------- server
def listening_sockets(pid: int) -> list[tuple[str, int]]:
    """(address, port) of the TCP sockets process ``pid`` listens on, from /proc."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        match = re.fullmatch(r"socket:\[(\d+)\]", target)
        if match:
            inodes.add(match.group(1))
    found = []
    for table, width in (("tcp", 8), ("tcp6", 32)):
        lines = Path(f"/proc/net/{table}").read_text().splitlines()[1:]
        for line in lines:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state != "0A" or inode not in inodes:   # 0A = LISTEN
                continue
            address_hex, port_hex = local.split(":")
            raw = bytes.fromhex(address_hex)
            # /proc prints each 32-bit word in host (little-endian) order
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
            family = socket.AF_INET if width == 8 else socket.AF_INET6
            found.append((socket.inet_ntop(family, raw), int(port_hex, 16)))
    return found


pytestmark_linux = pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc")


@pytestmark_linux
def test_listening_socket_reader_sees_wildcard_binds():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as wildcard, \
            socket.socket(socket.AF_INET, socket.SOCK_STREAM) as loopback:
        wildcard.bind(("0.0.0.0", 0))
        wildcard.listen()
        loopback.bind(("127.0.0.1", 0))
        loopback.listen()
        found = listening_sockets(os.getpid())
        assert ("0.0.0.0", wildcard.getsockname()[1]) in found
        assert ("127.0.0.1", loopback.getsockname()[1]) in found


@pytestmark_linux
def test_server_listens_on_loopback_only(log):
    vis, url = start_server()
    try:
        pid = server_pid(vis)
        web_port = int(re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", url).group(1))
        zmq_port = int(re.fullmatch(r"tcp://127\.0\.0\.1:(\d+)", vis.window.zmq_url).group(1))
        found = listening_sockets(pid)
        assert {web_port, zmq_port} <= {port for _, port in found}
        assert found and all(address == "127.0.0.1" for address, _ in found), found
        # and it works: the viewer page is served and scene commands go through
        with urllib.request.urlopen(url, timeout=10) as response:
            assert b"MeshCat" in response.read()
        scene = Scene(vis, MASS)
        scene.update(log_row(log, 0))
    finally:
        stop_server(vis)
    assert server_pid(vis) is None
