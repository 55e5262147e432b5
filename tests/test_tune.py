"""`bid-wbc tune`: a controller computed from a robot's model (bid_wbc.tune), and `bid-wbc run`
using one (tuned in memory) for a multibody robot without a shipped controller."""
from __future__ import annotations

import json
import shutil
import tomllib

import numpy as np
import pytest

from bid_wbc.cli import main
from bid_wbc.config import load_controller
from bid_wbc.resources import data_dir
from bid_wbc.robot import load_robot
from bid_wbc.tune import tune, tuned_controller

from mb_measure import apexes, tilt_deg


def test_biped3d_tuned_is_close_to_the_hand_made_controller():
    tuned = tomllib.loads(tune(load_robot("biped3d"), "alternating").text)
    made = load_controller("biped3d").template
    template = tuned["template"]
    assert template["mass"] == pytest.approx(made.mass, abs=1e-6)
    for key in ("apex_height", "touchdown_height"):
        assert template[key] == pytest.approx(getattr(made, key), rel=0.05), key
    assert template["stance_time"] == pytest.approx(0.15, rel=0.10)
    # sway_offset: tune's 0.3 x half the hip width (0.03 m here); biped3d.toml plans none, its
    # push tuning (the 40 N s lateral pushes fell with a planned sway, docs/robots.md)
    assert template["sway_offset"] == pytest.approx(0.03, rel=0.10) and made.sway_offset == 0.0
    assert template["swing_height"] == pytest.approx(0.12, rel=0.10)
    assert template["command_accel"] == pytest.approx(1.0, rel=0.05)
    wbc = tuned["wbc"]
    assert wbc["w_angular_momentum"] == 5.0 and wbc["w_posture"] == 1e-4
    assert wbc["swing_kp"] == pytest.approx(900.0, rel=0.05)
    assert wbc["mu"] == 0.55


def test_every_value_has_a_comment_and_the_file_loads(tmp_path):
    path = tmp_path / "g1.toml"
    assert main(["tune", "g1", "--out", str(path), "--gait", "two_feet"]) == 0
    controller = load_controller(path)
    assert controller.template.gait == "two_feet"
    assert controller.template.mass == pytest.approx(load_robot("g1").mass, abs=1e-6)
    for line in path.read_text().splitlines():
        if "=" in line and not line.startswith(("#", "description", "cmp_nodes", "first_stance",
                                                "gait", "eps_abs", "max_iter", "strict")):
            assert "#" in line, line


def _tune_and_hop(tmp_path, robot: str) -> dict:
    """``bid-wbc tune ROBOT --gait two_feet --out x.toml``, then ``bid-wbc run --robot ROBOT
    --controller x.toml --speed 0,0 --duration 6``, in ``tmp_path`` (the working folder): the
    run ended ok with 10+ hops, each apex from the 3rd within 3 cm of the tuned design, the CoM
    within 10 cm of its start, tilt < 10 degrees after 1 s; returns the log."""
    assert main(["tune", robot, "--out", "x.toml", "--gait", "two_feet"]) == 0
    design = load_controller(tmp_path / "x.toml").template.apex_height
    status = main(["run", "--robot", robot, "--controller", "x.toml", "--speed", "0,0",
                   "--duration", "6", "--quiet", "--out", "out"])
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert status == 0 and summary["status"] == "ok", summary["reason"]
    log = dict(np.load(tmp_path / "out" / "log.npz"))
    heights = apexes(log)
    assert len(heights) >= 10
    assert np.all(np.abs(heights[2:] - design) < 0.03), (design, heights)
    assert np.abs(log["com_pos"][:, :2] - log["com_pos"][0, :2]).max() < 0.10  # in place
    assert tilt_deg(log)[log["t"] > 1.0].max() < 10.0
    return log


def test_tuned_two_feet_hops_in_place_on_biped3d_point(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _tune_and_hop(tmp_path, "biped3d_point")
    printed = capsys.readouterr().out
    assert "stance" in printed and "wrote x.toml" in printed


TALOS = """description = "PAL Robotics' Talos humanoid (example-robot-data), written by a test"
urdf = { package = "example-robot-data", path = "robots/talos_data/robots/talos_full_v2.urdf" }
root_joint = "free_flyer"

[frames]
left_sole = { parent = "leg_left_6_link", xyz = [0.0, 0.0, -0.107] }
right_sole = { parent = "leg_right_6_link", xyz = [0.0, 0.0, -0.107] }

[contact]
model = "rigid_foot"
foot_frames = { left = "left_sole", right = "right_sole" }
mu = 0.8
max_leg_force = 5000.0
points = { left = [[0.1, 0.065, 0.0], [0.1, -0.065, 0.0], [-0.1, 0.065, 0.0], [-0.1, -0.065, 0.0]], right = [[0.1, 0.065, 0.0], [0.1, -0.065, 0.0], [-0.1, 0.065, 0.0], [-0.1, -0.065, 0.0]] }

[posture.joints]
leg_left_3_joint = -0.3
leg_left_4_joint = 0.6
leg_left_5_joint = -0.3
leg_right_3_joint = -0.3
leg_right_4_joint = 0.6
leg_right_5_joint = -0.3
"""
"""A robot.toml for a URDF of example-robot-data the project ships no robot or controller for:
Talos (93 kg, 44 actuated joints), its soles 0.2 x 0.13 m (the URDF's feet collide as meshes,
so the contact points are listed), its knees bent 0.6 rad."""


def test_tune_hops_a_robot_the_project_does_not_ship(tmp_path, monkeypatch):
    """``bid-wbc tune FOLDER --gait two_feet --out x.toml`` on the robot.toml above, then
    ``bid-wbc run --robot FOLDER --controller x.toml --speed 0,0 --duration 6``: it hops
    in place for 6 s, 10+ hops, each apex from the 3rd within 3 cm of the tuned design, the CoM
    within 10 cm of its start, tilt < 10 degrees after 1 s, no QP fallback, torques within the
    URDF's limits."""
    folder = tmp_path / "talos"
    folder.mkdir()
    (folder / "robot.toml").write_text(TALOS)
    monkeypatch.chdir(tmp_path)
    log = _tune_and_hop(tmp_path, str(folder))
    assert np.all(log["qp_status"] != 2)
    limits = load_robot(folder).torque_limits
    assert np.all(np.abs(log["tau"]) <= limits * (1 + 1e-9))


def test_run_without_a_shipped_controller_uses_a_tuned_one(tmp_path, capsys):
    folder = tmp_path / "mybiped"
    shutil.copytree(data_dir("robots") / "biped3d", folder)
    toml = folder / "robot.toml"
    toml.write_text(toml.read_text().replace('description = "50 kg biped',
                                             'description = "my 50 kg biped', 1))
    status = main(["run", "--robot", str(folder), "--speed", "0,0", "--duration", "3",
                   "--quiet", "--json"])
    captured = capsys.readouterr()
    assert "no controller named after robot mybiped: using a tuned one (bid-wbc tune" \
        in captured.err
    summary = json.loads(captured.out)
    assert status == 0 and summary["status"] == "ok", summary["reason"]
    assert summary["controller"] == "mybiped_tuned"
    assert summary["steps"] >= 5


def test_tuned_controller_is_never_paper_for_a_multibody_robot():
    controller, tuned = tuned_controller(load_robot("biped3d_point"), "two_feet")
    assert controller.template.mass == pytest.approx(50.0)
    assert controller.wbc["w_momentum"] == 1.0
    assert not tuned.warnings


@pytest.mark.parametrize("argv, field", [
    (["tune", "nosuchrobot", "--out", "{tmp}/x.toml"], "nosuchrobot"),
    (["tune", "biped3d", "--out", "{tmp}/x.toml", "--gait", "hop"], "--gait"),
    (["tune", "biped3d", "--out", "{tmp}"], "--out"),
    (["tune", "biped3d", "--out", "{tmp}/x.txt"], "--out"),
    (["tune", "biped3d", "--out", "{tmp}/missing/x.toml"], "--out"),
    (["tune", "point_mass_biped", "--out", "{tmp}/x.toml"], "multibody"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, field):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bid-wbc: error:") and field in err, err
    assert not (tmp_path / "x.toml").exists()


# ----------------------------------------------------------------- shipped = tune + overrides
@pytest.mark.parametrize("robot, gait, name", [
    ("g1", "two_feet", "g1_hop"), ("g1", "alternating", "g1"), ("bolt", "alternating", "bolt"),
    ("biped3d_point", "alternating", "biped3d_point")])
def test_shipped_controller_is_tune_plus_its_overrides(tmp_path, monkeypatch, capsys, robot,
                                                       gait, name):
    """controllers/<name>.toml is exactly what tune writes for ``robot`` with the shipped
    overrides controllers/overrides/<name>.toml (the command of its header, from any folder)."""
    shipped = data_dir("controllers") / f"{name}.toml"
    monkeypatch.chdir(tmp_path)
    out = tmp_path / f"{name}.toml"
    assert main(["tune", robot, "--gait", gait, "--overrides", name, "--out", str(out)]) == 0
    assert out.read_text() == shipped.read_text(), \
        f"regenerate: bid-wbc tune {robot} --gait {gait} --overrides {name} --out {shipped}"
    command = f"bid-wbc tune {robot} --gait {gait} --overrides {name} --out"
    assert command in (data_dir("overrides") / f"{name}.toml").read_text()
    items = tomllib.loads((data_dir("overrides") / f"{name}.toml").read_text())
    controller = load_controller(out)
    for item in items["override"]:
        table, key = item["key"].rsplit(".", 1)
        head = f"# {key}: not set" if item.get("unset") else f"{key} = "
        assert any(line.startswith(head) and "# override: " in line
                   for line in out.read_text().splitlines()), item["key"]
        if table == "template":
            value = getattr(controller.template, key)
            if isinstance(value, tuple):  # stance_time_schedule: (speed, T_s) pairs
                value = [list(pair) for pair in value]
            assert value == item.get("value"), item["key"]
    # the hoppers unset the command shaping; the runner keeps tune's
    assert (controller.template.command_accel is None) == (gait == "two_feet")


GOOD = '[[override]]\nkey = "template.stance_time"\nvalue = 0.16\nreason = "longer"\n'


@pytest.mark.parametrize("text, words", [
    ('[[override]]\nkey = "template.stance_tme"\nvalue = 0.16\nreason = "x"\n',
     ("template.stance_tme", "unknown key of [template]", "stance_time")),
    ('[[override]]\nkey = "stance_time"\nvalue = 0.16\nreason = "x"\n',
     ("stance_time", "the table one of template, wbc")),
    ('[[override]]\nkey = "wbc.posture.left_kne"\nvalue = 0.3\nreason = "x"\n',
     ("wbc.posture.left_kne", "unknown actuated joint", "L_KFE")),
    ('[[override]]\nkey = "template.stance_time"\nvalue = "0.16"\nreason = "x"\n',
     ("template.stance_time", "'0.16'", "must be a number (tune's: 0.15)")),
    ('[[override]]\nkey = "wbc.strict"\nvalue = 1\nreason = "x"\n',
     ("wbc.strict", "must be true or false")),
    ('[[override]]\nkey = "wbc.max_iter"\nvalue = 1.5\nreason = "x"\n',
     ("wbc.max_iter", "must be an integer")),
    ('[[override]]\nkey = "template.gait"\nvalue = 2\nreason = "x"\n',
     ("template.gait", "must be a string")),
    ('[[override]]\nkey = "wbc.w_posture"\nvalue = [1, 2]\nreason = "x"\n',
     ("wbc.w_posture", "a number, true / false, a string or a list of [number, number] pairs")),
    ('[[override]]\nkey = "wbc.w_posture"\nvalue = [[1, 2]]\nreason = "x"\n',
     ("wbc.w_posture", "must be a number")),
    ('[[override]]\nkey = "template.stance_time"\nvalue = [[1, 0.1]]\nreason = "x"\n',
     ("template.stance_time", "must be a number")),
    ('[[override]]\nkey = "template.stance_time_schedule"\nvalue = 0.15\nreason = "x"\n',
     ("template.stance_time_schedule", "must be a list of [number, number] pairs")),
    ('[[override]]\nkey = "template.stance_time_schedule"\nvalue = [[2.0, 0.15], [1.0, 0.12]]\n'
     'reason = "x"\n', ("template.stance_time_schedule", "speeds >= 0 and increasing")),
    ('[[override]]\nkey = "template.stance_time"\nvalue = -0.1\nreason = "x"\n',
     ("template.stance_time", "must be > 0")),
    ('[[override]]\nkey = "template.gravity"\nvalue = 9.81\nreason = "x"\n',
     ("template.gravity", "equals tune's value")),
    ('[[override]]\nkey = "template.reach_forward"\nunset = true\nreason = "x"\n',
     ("template.reach_forward", "nothing to unset")),
    ('[[override]]\nkey = "template.mass"\nunset = true\nreason = "x"\n',
     ("template.mass", "required")),
    ('[[override]]\nkey = "template.stance_time"\nvalue = 0.16\n', ("template.stance_time.reason",)),
    ('[[override]]\nkey = "template.stance_time"\nvalue = 0.16\nunset = true\nreason = "x"\n',
     ("template.stance_time", "exactly one")),
    ('[[override]]\nkey = "template.stance_time"\nvalue = 0.16\nreasons = "x"\n',
     ("override[1].reasons", "unknown key")),
    (GOOD + GOOD, ("override[2].key", "given twice")),
    ('[override]\nkey = "template.stance_time"\n', ("override", "[[override]] tables")),
    ('[[override]\n', ("malformed TOML",)),
    (None, ("overrides.toml", "no such file")),
    ("nosuch", ("override = 'nosuch'", "unknown name; known: biped3d_point, bolt, g1")),
])
def test_a_bad_override_is_one_line_and_exit_2(tmp_path, capsys, text, words):
    overrides = tmp_path / "overrides.toml"
    if text not in (None, "nosuch"):
        overrides.write_text(text)
    out = tmp_path / "x.toml"
    status = main(["tune", "biped3d_point", "--gait", "two_feet", "--out", str(out),
                   "--overrides", "nosuch" if text == "nosuch" else str(overrides)])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and err.startswith("bid-wbc: error:"), err
    assert "Traceback" not in err
    for word in words:
        assert word in err, (word, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == (["overrides.toml"] if
                                                           overrides.exists() else [])


def test_a_good_override_replaces_tunes_value_with_its_reason(tmp_path, capsys):
    overrides = tmp_path / "overrides.toml"
    overrides.write_text(GOOD + '[[override]]\nkey = "wbc.flight.posture_leg_weight"\nvalue = 0.5\n'
                         'reason = "lighter legs in flight"\n')
    out = tmp_path / "x.toml"
    assert main(["tune", "biped3d_point", "--gait", "two_feet", "--out", str(out),
                 "--overrides", str(overrides)]) == 0
    assert "2 overrides from" in capsys.readouterr().out
    text = out.read_text()
    assert "stance_time = 0.16               # override: longer\n" in text
    assert "# tuned: 0.15 (T_s [s]:" in text
    assert "posture_leg_weight = 0.5         # override: lighter legs in flight\n" \
           "                                 # tuned: not set ([wbc]'s, the default 1.0)" in text
    controller = load_controller(out)
    assert controller.template.stance_time == 0.16
    assert controller.wbc["flight"]["posture_leg_weight"] == 0.5
