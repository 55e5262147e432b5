"""`bid-wbc run --robot biped3d`: the CLI with a multibody robot in MuJoCo.

User errors in the robot or the controller are one line on stderr naming the field, exit 2, and
nothing runs (no Meshcat server, nothing written); a short real run writes the multibody log.
"""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import bid_wbc.viz
from bid_wbc.cli import main
from bid_wbc.resources import data_dir
from bid_wbc.robot import load_robot

ROBOTS = data_dir("robots")
CONTROLLERS = data_dir("controllers")


def robot_copy(tmp_path, toml=None, urdf=None) -> str:
    """A copy of robots/biped3d with its robot.toml / URDF text edited by ``toml`` / ``urdf``."""
    folder = tmp_path / "biped3d"
    shutil.copytree(ROBOTS / "biped3d", folder)
    for name, edit in (("robot.toml", toml), ("biped3d.urdf", urdf)):
        if edit is not None:
            path = folder / name
            text = path.read_text()
            edited = edit(text)
            assert edited != text, name
            path.write_text(edited)
    return str(folder / "robot.toml")


def remove_inertial(link: str):
    def edit(text: str) -> str:
        start = text.index(f'<link name="{link}">')
        begin = text.index("<inertial>", start)
        end = text.index("</inertial>", begin) + len("</inertial>")
        return text[:begin] + text[end:]
    return edit


def heavier_controller(tmp_path) -> str:
    text = (CONTROLLERS / "biped3d.toml").read_text()
    assert "mass = 50.0" in text
    path = tmp_path / "heavy.toml"
    path.write_text(text.replace("mass = 50.0", "mass = 60.0", 1))
    return str(path)


CASES = {
    "unknown contact point frame": (
        lambda tmp: ["--robot", robot_copy(tmp, toml=lambda t: t.replace(
            "mu = 0.8", 'points = { left = ["left_heel"] }\nmu = 0.8', 1))],
        "contact.points.left[0]"),
    "unknown posture joint": (
        lambda tmp: ["--robot", robot_copy(tmp, toml=lambda t: t.replace(
            "left_knee = 0.7", "left_kne = 0.7", 1))],
        "posture.joints.left_kne"),
    "unknown torque-limit joint": (
        lambda tmp: ["--robot", robot_copy(tmp, toml=lambda t: t + "\n[limits]\ntorque = { left_elbow = 50.0 }\n")],
        "limits.torque.left_elbow"),
    "link without inertial": (
        lambda tmp: ["--robot", robot_copy(tmp, urdf=remove_inertial("left_shank"))],
        "urdf"),
    "missing mesh": (
        lambda tmp: ["--robot", robot_copy(tmp, urdf=lambda t: t.replace(
            '<sphere radius="0.05"/>', '<mesh filename="meshes/shank.stl"/>', 1))],
        "meshes/shank.stl"),
    "controller mass differs from the robot's": (
        lambda tmp: ["--robot", "biped3d", "--controller", heavier_controller(tmp)],
        "template.mass"),
    "projection instead of the QP": (
        lambda tmp: ["--robot", "biped3d", "--controller", "biped3d", "--no-qp"],
        "tracker"),
    "no projection": (
        lambda tmp: ["--robot", "biped3d", "--controller", "biped3d", "--no-projection"],
        "tracker"),
    "point-mass leg-length limit": (
        lambda tmp: ["--robot", "biped3d", "--controller", "biped3d", "--max-leg-length", "1.2"],
        "max_leg_length"),
    "unknown gait": (
        lambda tmp: ["--robot", "biped3d", "--controller", "biped3d", "--gait", "hopping"],
        "--gait"),
    "two feet on the point mass": (
        lambda tmp: ["--gait", "two_feet"],
        "template.gait"),
}


@pytest.fixture
def no_server(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a Meshcat server was started for a run that cannot run")
    monkeypatch.setattr(bid_wbc.viz, "start_server", refuse)


@pytest.mark.parametrize("case", list(CASES))
def test_user_errors_are_one_line_exit_2_and_nothing_runs(case, tmp_path, capsys, no_server):
    make_args, field = CASES[case]
    out, html = tmp_path / "out", tmp_path / "run.html"
    argv = ["run", *make_args(tmp_path), "--duration", "0.5", "--out", str(out),
            "--html", str(html), "--view"]
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("bid-wbc: error: ") and field in err[0], err[0]
    assert "Traceback" not in captured.err and captured.out == ""
    assert not out.exists() and not html.exists()


def test_short_run_writes_the_multibody_log_and_view_replays_it(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["run", "--robot", "biped3d", "--controller", "biped3d", "--speed", "0,0",
            "--duration", "1", "--out", str(out)]
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and lines[0].startswith("ok: constant with biped3d")
    assert "biped3d in MuJoCo, alternating gait" in lines[0]
    with np.load(out / "log.npz") as data:
        log = {key: data[key] for key in data.files}
    assert log["q"].shape == (1000, 19) and log["v"].shape == (1000, 18)
    assert log["tau"].shape == (1000, 12) and log["foot_force"].shape == (1000, 2, 3)
    assert log["robot"].shape == () and str(log["robot"]) == "biped3d"
    assert np.all(np.isfinite(log["q"]))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["options"]["robot"] == "biped3d"

    html = tmp_path / "replay.html"
    assert main(["view", str(out / "log.npz"), "--html", str(html)]) == 0
    assert html.stat().st_size > 100_000
    assert f"wrote {html}" in capsys.readouterr().out


def test_gait_option_and_view_draw_the_robot(tmp_path, capsys, monkeypatch):
    """``--gait two_feet`` reaches the loop; ``--view`` starts the server at the first tick and
    draws the robot named by --robot with force arrows scaled by the robot's mass."""
    import meshcat

    from bid_wbc.viz import RecordingWindow

    views = []

    class FakeLiveView:
        def __init__(self, vis, mass, dt, wait=False, robot=None, **kwargs):
            views.append(dict(mass=mass, dt=dt, wait=wait, robot=robot, ticks=0))

        def on_tick(self, row):
            assert "q" in row and row["q"].shape == (19,)
            views[-1]["ticks"] += 1

    monkeypatch.setattr(bid_wbc.viz, "start_server",
                        lambda *a, **k: (meshcat.Visualizer(window=RecordingWindow()), "http://x"))
    monkeypatch.setattr(bid_wbc.viz, "LiveView", FakeLiveView)
    out = tmp_path / "out"
    argv = ["run", "--robot", "biped3d", "--controller", "biped3d", "--speed", "0,0",
            "--duration", "0.3", "--gait", "two_feet", "--view", "--out", str(out)]
    assert main(argv) == 0
    robot_mass = load_robot("biped3d").mass   # 50 kg up to round-off: the robot's, not 50.0
    assert views == [dict(mass=robot_mass, dt=0.001, wait=True, robot="biped3d", ticks=300)]
    text = capsys.readouterr().out
    assert "Meshcat viewer: http://x" in text and "two_feet gait" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["options"]["gait"] == "two_feet"
    with np.load(out / "log.npz") as data:
        assert data["com_plan"].shape[0] == 300   # --view records the planned path
