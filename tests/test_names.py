"""Names and paths: a bare name is the shipped item, whatever lies in the working directory.

``--robot NAME``, ``--controller NAME``, ``--scenario NAME``, the names of a sweep file and
``check-robot NAME`` all go through :func:`bid_wbc.resources.resolve`.  A path (a separator or
a ``.toml`` suffix) is the local file; a folder holding a ``robot.toml`` is also a robot, and a
bare name that is both that and a shipped robot is an error (one line, exit 2).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bid_wbc.cli import main
from bid_wbc.errors import ConfigError
from bid_wbc.resources import data_dir, resolve

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--duration", "0.01"]


def shipped(kind: str, name: str) -> Path:
    folder = data_dir(kind)
    return (folder / name / "robot.toml") if kind == "robots" else folder / f"{name}.toml"


@pytest.fixture
def decoys(tmp_path, monkeypatch):
    """A working directory full of things named like shipped items, none of them an item:
    folders ``g1``, ``paper``, ``point_mass_biped``, ``fig7_accelerate``, files ``default``,
    ``raibert``, ``biped3d`` (no suffix, not TOML)."""
    for folder in ("g1", "paper", "point_mass_biped", "fig7_accelerate", "biped3d_hop"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "notes.txt").write_text("not a robot\n")
    for name in ("default", "raibert", "biped3d"):
        (tmp_path / name).write_text("not TOML at all [[[\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("bid-wbc: error: ") and "Traceback" not in captured.err
    return lines[0]


# ----------------------------------------------------------------------------- the resolver
@pytest.mark.parametrize("kind,name", [
    ("robots", "g1"), ("robots", "point_mass_biped"), ("robots", "biped3d"),
    ("controllers", "g1"), ("controllers", "paper"), ("controllers", "raibert"),
    ("controllers", "biped3d"), ("controllers", "biped3d_hop"),
    ("scenarios", "default"), ("scenarios", "fig7_accelerate"),
])
def test_a_local_folder_or_file_never_shadows_a_shipped_name(decoys, kind, name):
    assert Path(name).exists()
    assert resolve(kind, name) == shipped(kind, name)


def test_plain_names_with_nothing_local_are_shipped(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for kind, name in [("robots", "bolt"), ("controllers", "paper"),
                       ("scenarios", "fig8_joystick")]:
        assert resolve(kind, name) == shipped(kind, name)


def test_paths_name_the_local_item(decoys):
    robot = decoys / "mine"
    shutil.copytree(ROOT / "robots" / "point_mass_biped", robot)
    (decoys / "my.toml").write_text((ROOT / "controllers" / "paper.toml").read_text())
    assert resolve("robots", "./mine") == Path("./mine/robot.toml")
    assert resolve("robots", str(robot)) == robot / "robot.toml"
    assert resolve("robots", "mine/robot.toml") == Path("mine/robot.toml")
    assert resolve("controllers", "my.toml") == Path("my.toml")
    assert resolve("controllers", "./raibert") == Path("./raibert")  # explicit: the local file
    # a local robot folder that is not also a shipped name: the folder
    assert resolve("robots", "mine") == Path("mine/robot.toml")


@pytest.mark.parametrize("kind,value,what", [
    ("robots", "./g1", "robot = './g1': a folder without a robot.toml"),
    ("controllers", "./paper", "controller = './paper': a folder, not a .toml file"),
    ("scenarios", "missing.toml", "scenario = 'missing.toml': no such file"),
    ("robots", "nobody", "robot = 'nobody': unknown name; known: "),
    ("controllers", "notes", "controller = 'notes': unknown name; known: "),
])
def test_paths_that_hold_nothing_and_unknown_names(decoys, kind, value, what):
    (decoys / "notes").write_text("x\n")
    with pytest.raises(ConfigError) as info:
        resolve(kind, value)
    assert str(info.value).startswith(what)
    if value == "notes":
        assert str(info.value).endswith("for the file here write ./notes")


def test_a_shipped_name_that_is_also_a_local_robot_folder_is_ambiguous(decoys):
    shutil.copytree(ROOT / "robots" / "point_mass_biped", decoys / "bolt")
    with pytest.raises(ConfigError) as info:
        resolve("robots", "bolt")
    message = str(info.value)
    assert message.startswith("robot = 'bolt': ambiguous: ")
    assert "for the folder write ./bolt" in message
    assert str(data_dir("robots") / "bolt") in message  # how to pick the shipped one
    # both spellings the message offers resolve
    assert resolve("robots", "./bolt") == Path("./bolt/robot.toml")
    assert resolve("robots", str(data_dir("robots") / "bolt")) == shipped("robots", "bolt")


def test_the_shipped_robot_folder_itself_is_not_ambiguous(monkeypatch):
    monkeypatch.chdir(data_dir("robots"))
    assert resolve("robots", "g1") == shipped("robots", "g1")


# ----------------------------------------------------------------------------- the CLI
def test_the_reported_case_end_to_end(decoys):
    """``bid-wbc run --robot g1 --controller g1`` beside a folder ``g1`` runs the shipped G1."""
    bid_wbc = Path(sys.executable).with_name("bid-wbc")
    command = [str(bid_wbc)] if bid_wbc.exists() else [sys.executable, "-m", "bid_wbc.cli"]
    done = subprocess.run(command + ["run", "--robot", "g1", "--controller", "g1", "--speed",
                                     "0,0", *TINY], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("ok: constant with g1 (qp on g1 in MuJoCo")
    assert "error" not in done.stderr


@pytest.mark.parametrize("args,start", [
    ([], "ok: default with paper"),                                   # file ./default
    (["--controller", "paper"], "ok: default with paper"),            # folder ./paper
    (["--controller", "raibert"], "ok: default with raibert"),        # file ./raibert
    (["--scenario", "fig7_accelerate"], "ok: fig7_accelerate with paper"),  # folder
    (["--robot", "point_mass_biped", "--controller", "paper"], "ok: default with paper (qp"),
])
def test_run_uses_the_shipped_items(decoys, capsys, args, start):
    no_qp = [] if "--robot" in args else ["--no-qp"]
    assert main(["run", *args, *no_qp, *TINY]) == 0
    assert capsys.readouterr().out.startswith(start)


def test_run_default_controller_of_a_shipped_robot_beside_its_folder(decoys, capsys):
    """``--robot biped3d`` (a local file ``biped3d`` too) defaults to the controller biped3d."""
    assert main(["run", "--robot", "biped3d", "--speed", "0,0", *TINY]) == 0
    assert capsys.readouterr().out.startswith("ok: constant with biped3d (qp on biped3d")


def test_run_with_an_ambiguous_robot_is_one_line_and_exit_2(decoys, capsys):
    shutil.rmtree(decoys / "g1")
    shutil.copytree(ROOT / "robots" / "point_mass_biped", decoys / "g1")
    out = decoys / "out"
    assert main(["run", "--robot", "g1", "--controller", "g1", "--out", str(out), *TINY]) == 2
    line = one_error_line(capsys)
    assert line.startswith("bid-wbc: error: robot = 'g1': ambiguous: ")
    assert "for the folder write ./g1" in line
    assert not out.exists()
    # the local one, as the message says
    assert main(["run", "--robot", "./g1", "--controller", "paper", "--json", *TINY]) == 0
    assert json.loads(capsys.readouterr().out)["options"]["robot"] == "./g1"


def test_run_with_a_local_path_that_is_no_item_is_one_line(decoys, capsys):
    assert main(["run", "--controller", "./paper", "--no-qp", *TINY]) == 2
    assert one_error_line(capsys) == ("bid-wbc: error: controller = './paper': a folder, not a "
                                      ".toml file")


def test_check_robot_names_the_shipped_robot(decoys, capsys):
    assert main(["check-robot", "g1", "--configurations", "2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("robot g1: ") and "g1_description" in out and "OK" in out


def test_check_robot_ambiguous_and_local(decoys, capsys):
    shutil.copytree(ROOT / "robots" / "biped3d", decoys / "biped3d_copy")
    shutil.copytree(ROOT / "robots" / "biped3d", decoys / "bolt")
    assert main(["check-robot", "bolt", "--configurations", "2"]) == 2
    assert one_error_line(capsys).startswith("bid-wbc: error: robot = 'bolt': ambiguous: ")
    assert main(["check-robot", "biped3d_copy", "--configurations", "2"]) == 0
    assert capsys.readouterr().out.startswith("robot biped3d_copy: ")


# ----------------------------------------------------------------------------- sweep files
def test_sweep_names_are_the_shipped_items(decoys):
    from bid_wbc.run import RunOptions, simulate
    from bid_wbc.sweep import load_sweep
    from bid_wbc.sweep.runner import base_scenario

    spec_path = decoys / "tiny.toml"
    spec_path.write_text('controller = ["paper", "raibert"]\nrobot = "point_mass_biped"\n'
                         'tracker = "qp"\nscenario = "default"\n'
                         '[axes]\npush_force = [0.0]\n')
    spec = load_sweep(spec_path)
    assert spec.controllers == ("paper", "raibert") and spec.robot == "point_mass_biped"
    assert resolve("controllers", "raibert") == shipped("controllers", "raibert")
    assert resolve("robots", spec.robot) == shipped("robots", "point_mass_biped")
    assert resolve("scenarios", spec.scenario) == shipped("scenarios", "default")
    for task in spec.tasks():  # each run loads its names as a sweep worker does
        scenario = base_scenario(task, 0.01)
        assert scenario.name == "default"
        result = simulate(task.controller, scenario,
                          RunOptions(tracker=task.tracker, robot=task.robot))
        assert result.summary["status"] == "ok"


def test_sweep_with_an_ambiguous_robot_fails_with_the_same_error(decoys):
    """The sweep file is refused when it is read (it needs the robot for its defaults)."""
    from bid_wbc.sweep import load_sweep

    shutil.copytree(ROOT / "robots" / "point_mass_biped", decoys / "bolt")
    spec_path = decoys / "tiny.toml"
    spec_path.write_text('robot = "bolt"\ntracker = "qp"\n[axes]\npush_force = [0.0]\n')
    with pytest.raises(ConfigError, match=r"robot = 'bolt': ambiguous: .*write ./bolt"):
        load_sweep(spec_path).tasks()
