"""Bad input gets a clear error naming the field, and nothing runs; falls end with a status."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bid_wbc.cli import main
from bid_wbc.config import load_controller
from bid_wbc.errors import ConfigError
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario, load_scenario
from bid_wbc.sim import ForceWindow
from conftest import assert_finite_log

PAPER = Path(__file__).resolve().parents[1] / "controllers" / "paper.toml"


def controller_with(tmp_path, old: str, new: str) -> Path:
    text = PAPER.read_text()
    assert old in text
    path = tmp_path / "ctrl.toml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("old,new,field", [
    ("mass = 50.0", "mass = -50.0", "template.mass"),
    ("mass = 50.0", "mass = 0.0", "template.mass"),
    ("stance_time = 0.15", "stance_time = 0.0", "template.stance_time"),
    ("touchdown_height = 1.0", "touchdown_height = 1.2", "template.touchdown_height"),
    ("touchdown_height = 1.0", "touchdown_height = 1.1", "template.touchdown_height"),
    ("mass = 50.0", "mass = nan", "template.mass"),
    ("mass = 50.0", 'mass = "heavy"', "template.mass"),
    ("mass = 50.0", "mas = 50.0", "template.mas"),
    ("mass = 50.0", "", "template.mass"),
    ("cmp_nodes = 16", "cmp_nodes = 3", "template.cmp_nodes"),
    ('first_stance_leg = "left"', 'first_stance_leg = "middle"', "template.first_stance_leg"),
    ("stance_time = 0.15", "stance_time = 0.15\nstance_time_schedule = [[4.5, 0.13], [3.5, 0.15]]",
     "template.stance_time_schedule"),
    ("stance_time = 0.15", 'stance_time = 0.15\nstance_time_schedule = "fast"',
     "template.stance_time_schedule"),
    ("stance_time = 0.15", "stance_time = 0.15\nstance_time_schedule = [[4.0, nan]]",
     "template.stance_time_schedule"),
    ("stance_time = 0.15", "stance_time = 0.15\nswing_landing_speed = -0.25",
     "template.swing_landing_speed"),
    ("stance_time = 0.15", "stance_time = 0.15\nswing_landing_speed = nan",
     "template.swing_landing_speed"),
    ("stance_time = 0.15", "stance_time = 0.15\nflat_landing_speed = -0.1",
     "template.flat_landing_speed"),
    ("stance_time = 0.15", 'stance_time = 0.15\nflat_landing_speed = "fast"',
     "template.flat_landing_speed"),
    ("stance_time = 0.15", "stance_time = 0.15\nflat_landing_speed_schedule = [[3.0, 0.3], [2.6, 0.0]]",
     "template.flat_landing_speed_schedule"),
    ("stance_time = 0.15", "stance_time = 0.15\nflat_landing_speed_schedule = [[2.6, -0.1]]",
     "template.flat_landing_speed_schedule"),
    ("stance_time = 0.15", 'stance_time = 0.15\nflat_landing_speed_schedule = 0.3',
     "template.flat_landing_speed_schedule"),
    ("stance_time = 0.15", 'stance_time = 0.15\nlanding_leg_margin = "short"',
     "template.landing_leg_margin"),
    ("stance_time = 0.15", "stance_time = 0.15\nlanding_leg_margin = -0.01",
     "template.landing_leg_margin"),
    ("stance_time = 0.15", "stance_time = 0.15\nobstacle_apex_height = 0.0",
     "template.obstacle_apex_height"),
    ("stance_time = 0.15", 'stance_time = 0.15\nobstacle_apex_height = "high"',
     "template.obstacle_apex_height"),
    ("stance_time = 0.15", "stance_time = 0.15\nobstacle_foothold_margin = -0.03",
     "template.obstacle_foothold_margin"),
    ("stance_time = 0.15", "stance_time = 0.15\nobstacle_foothold_margin = 2.0",
     "template.obstacle_foothold_margin"),
])
def test_bad_controller_values_name_the_field(tmp_path, old, new, field, capsys):
    path = controller_with(tmp_path, old, new)
    with pytest.raises(ConfigError) as info:
        load_controller(path)
    assert field in str(info.value)
    # the CLI: exit 2, one line naming the field, no traceback, nothing run
    out_dir = tmp_path / "out"
    assert main(["run", "--controller", str(path), "--no-qp", "--out", str(out_dir)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0] and "Traceback" not in err[0]
    assert not out_dir.exists()


def test_malformed_and_incomplete_toml(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[template\nmass = 50\n")
    with pytest.raises(ConfigError, match="malformed TOML"):
        load_controller(bad)
    empty = tmp_path / "empty.toml"
    empty.write_text('description = "nothing"\n')
    with pytest.raises(ConfigError, match="template"):
        load_controller(empty)
    assert main(["run", "--controller", str(bad)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_unknown_controller_lists_the_known_ones(capsys):
    with pytest.raises(ConfigError, match="known: .*paper"):
        load_controller("no_such_controller")
    assert main(["run", "--controller", "no_such_controller"]) == 2
    assert "controller" in capsys.readouterr().err


@pytest.mark.parametrize("argv,word", [
    (["run", "--dt", "0"], "--dt"),
    (["run", "--dt", "-0.001"], "--dt"),
    (["run", "--duration", "nan"], "--duration"),
    (["run", "--speed", "nan,0"], "--speed"),
    (["run", "--speed", "inf,0"], "--speed"),
    (["run", "--speed", "2"], "--speed"),
    (["run", "--yaw-rate", "inf"], "--yaw-rate"),
    (["run", "--push", "0,50,0@3"], "--push"),
    (["run", "--push", "0,50@3:4"], "--push"),
    (["run", "--push", "0,50,0@4:3"], "--push"),
    (["run", "--scenario", "no_such_scenario"], "scenario"),
    (["run", "--frobnicate"], "unrecognized"),
    (["fly"], "invalid choice"),
    (["view", "/nonexistent/log.npz"], "log"),
])
def test_cli_user_errors_exit_2_with_one_line(argv, word, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert word in err[0]


def test_scenario_commands_must_be_finite(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("duration = 2.0\n[joystick]\nkeyframes = [[0.0, nan, 0.0, 0.0]]\n")
    with pytest.raises(ConfigError, match="joystick.keyframes"):
        load_scenario(path)
    path.write_text("duration = 2.0\n[[push]]\nforce = [0.0, inf, 0.0]\nstart = 1.0\nend = 2.0\n")
    with pytest.raises(ConfigError, match=r"push\[0\].force"):
        load_scenario(path)
    path.write_text("duration = 2.0\ndt = 0.0\n")
    with pytest.raises(ConfigError, match="dt"):
        load_scenario(path)
    with pytest.raises(ConfigError, match="speed.vx"):
        JoystickSchedule.constant(float("nan"), 0.0, 0.0)
    with pytest.raises(ConfigError, match="dt"):
        Scenario(duration=1.0, dt=-1e-3)


def test_cli_traceback_free_in_a_real_process(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "bid_wbc", "run", "--speed", "x,y"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


def test_state_without_plan_ends_with_fell_and_no_nan():
    at_floor = Scenario(duration=1.0, com_pos=(0.0, 0.0, 0.0), name="floor")
    result = simulate("paper", at_floor, RunOptions(tracker="projection"))
    assert result.summary["status"] == "fell"
    assert "floor" in result.summary["reason"]
    assert result.summary["ticks"] == 0
    crush = Scenario(duration=4.0, joystick=JoystickSchedule.constant(1.0, 0.0, 0.0),
                     pushes=(ForceWindow((0.0, 0.0, -3000.0), 1.0, 4.0),), name="crush")
    result = simulate("paper", crush, RunOptions(tracker="projection"))
    assert result.summary["status"] == "fell" and result.summary["reason"]
    assert 1000 < result.summary["ticks"] < 4000
    assert_finite_log(result.log)


def test_leg_length_limit_ends_the_run():
    push = Scenario(duration=6.0, joystick=JoystickSchedule.constant(1.0, 0.0, 0.0),
                    pushes=(ForceWindow((0.0, 3000.0, 0.0), 1.0, 5.0),), name="lateral")
    result = simulate("paper", push, RunOptions(tracker="projection", max_leg_length=3.0))
    assert result.summary["status"] == "fell"
    assert "max_leg_length" in result.summary["reason"]
    lengths = np.linalg.norm(result.log["com_pos"] - result.log["foot_pos"][
        np.arange(result.summary["ticks"]), np.maximum(result.log["stance_leg"], 0)], axis=1)
    assert np.all(lengths[result.log["stance_leg"] >= 0] <= 3.0 + 1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_random_joystick_and_pushes_never_leave_nan(seed):
    """Random (seeded) joystick schedules and pushes, both pipelines: the run ends "ok" or
    "fell" with a reason, and the log is finite."""
    rng = np.random.default_rng(seed)
    times = np.sort(rng.uniform(0.0, 3.0, 5))
    frames = np.column_stack((np.r_[0.0, times], rng.uniform(-4, 6, 6), rng.uniform(-2, 2, 6),
                              rng.uniform(-2, 2, 6)))
    pushes = tuple(ForceWindow(tuple(rng.uniform(-800, 800, 3)), t0, t0 + rng.uniform(0.05, 0.8))
                   for t0 in rng.uniform(0.0, 3.0, 2))
    scenario = Scenario(duration=3.0, joystick=JoystickSchedule(frames, "linear"), pushes=pushes)
    for tracker in ("qp", "projection"):
        result = simulate("paper", scenario, RunOptions(tracker=tracker))
        assert result.summary["status"] in ("ok", "fell")
        assert (result.summary["status"] == "ok") == (result.summary["reason"] == "")
        assert_finite_log(result.log)


def test_unwritable_output_is_a_one_line_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["run", "--no-qp", "--duration", "0.5", "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(blocker) in err[0]


@pytest.mark.parametrize("value", ["-0.1", "0.0", "nan", '"small"'])
def test_a_bad_angular_momentum_error_bound_is_one_line(tmp_path, value, capsys):
    """``[wbc] angular_momentum_error_max``: > 0 [rad] or absent; anything else is one line
    naming it, exit 2, nothing written."""
    path = controller_with(tmp_path, "[wbc]\n", f"[wbc]\nangular_momentum_error_max = {value}\n")
    out_dir = tmp_path / "out"
    assert main(["run", "--controller", str(path), "--duration", "1", "--out", str(out_dir)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "wbc.angular_momentum_error_max" in err[0], err
    assert not out_dir.exists()
