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
    assert template["sway_offset"] == pytest.approx(made.sway_offset, rel=0.10)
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


def test_tuned_two_feet_hops_in_place_on_biped3d_point(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "biped3d_point", "--out", "x.toml", "--gait", "two_feet"]) == 0
    printed = capsys.readouterr().out
    assert "stance" in printed and "wrote x.toml" in printed
    design = load_controller(tmp_path / "x.toml").template.apex_height
    status = main(["run", "--robot", "biped3d_point", "--controller", "x.toml", "--speed", "0,0",
                   "--duration", "6", "--quiet", "--out", "out"])
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert status == 0 and summary["status"] == "ok", summary["reason"]
    log = dict(np.load(tmp_path / "out" / "log.npz"))
    heights = apexes(log)
    assert len(heights) >= 10
    assert np.all(np.abs(heights[2:] - design) < 0.03), (design, heights)
    assert np.abs(log["com_pos"][:, :2]).max() < 0.10      # in place
    assert tilt_deg(log)[log["t"] > 1.0].max() < 10.0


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
