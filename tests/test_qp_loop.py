"""The whole-body QP in the closed loop (template -> QP -> point-mass simulator)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bid_wbc.analysis import touchdown_crossings
from bid_wbc.cli import main
from bid_wbc.config import load_controller
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario, load_scenario
from bid_wbc.tracking import ACTIVE_FORCE_LIMIT, ACTIVE_FRICTION
from conftest import G, assert_finite_log

PAPER = Path(__file__).resolve().parents[1] / "controllers" / "paper.toml"


def controller_with_wbc(tmp_path, **overrides) -> Path:
    text = PAPER.read_text()
    for key, value in overrides.items():
        lines = [line for line in text.splitlines() if not line.startswith(f"{key} =")]
        text = "\n".join(lines) + f"\n{key} = {value}\n"  # [wbc] is the last table
    path = tmp_path / "ctrl.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def default_runs():
    """The default scenario (accelerate, turn, push) with both pipelines."""
    scenario = load_scenario("default")
    return (simulate("paper", scenario, RunOptions(tracker="qp")),
            simulate("paper", scenario, RunOptions(tracker="projection")))


def test_qp_equals_the_projection_tick_for_tick(default_runs):
    qp, projection = default_runs
    assert qp.summary["status"] == "ok" and qp.summary["ticks"] == 12000
    log = qp.log
    stance = np.flatnonzero(log["stance_leg"] >= 0)
    assert stance.size > 3000
    com = log["com_pos"][stance]
    foot = log["foot_pos"][stance, log["stance_leg"][stance]]
    u = (foot - com) / np.linalg.norm(foot - com, axis=1)[:, None]
    expected = u * np.einsum("ij,ij->i", u, log["f_leg_des"][stance])[:, None]  # (29)
    error = np.linalg.norm(log["f_leg"][stance] - expected, axis=1)
    scale = np.linalg.norm(expected, axis=1)
    assert np.all(error <= 1e-6 * scale + 1e-9)
    assert np.all(log["qp_status"][stance] == 1)  # solved, no fallback
    assert np.all(log["qp_active"][stance] == 0)  # every inequality inactive
    assert np.all(log["qp_status"][log["stance_leg"] < 0] == 0)  # flight: no QP needed
    # the second pipeline runs the same gait
    td_qp = touchdown_crossings(log, 1.0, G)
    td_pr = touchdown_crossings(projection.log, 1.0, G)
    assert len(td_qp) == len(td_pr)
    for a, b in zip(td_qp, td_pr):
        assert abs(a.t - b.t) < 1e-6 and np.max(np.abs(a.pos - b.pos)) < 1e-5


def test_force_limit_below_the_peak_is_respected_and_the_robot_runs(tmp_path, default_runs):
    peak = default_runs[0].summary["max_leg_force"]
    limit = 0.85 * peak
    path = controller_with_wbc(tmp_path, max_leg_force=f"{limit:.1f}")
    scenario = Scenario(duration=8.0, joystick=JoystickSchedule.constant(2.0, 0.0, 0.0))
    run = simulate(load_controller(path), scenario, RunOptions(tracker="qp"))
    assert run.summary["status"] == "ok", run.summary["reason"]
    assert_finite_log(run.log)
    force = np.linalg.norm(run.log["f_leg"], axis=1)
    assert force.max() <= float(f"{limit:.1f}") * (1 + 1e-9)
    assert np.count_nonzero(run.log["qp_active"] & ACTIVE_FORCE_LIMIT) > 20
    assert run.summary["steps"] >= 15


@pytest.mark.parametrize("mu", [0.3, 0.05])
def test_small_mu_binds_friction_and_never_gives_nan(tmp_path, mu):
    path = controller_with_wbc(tmp_path, mu=mu)
    scenario = Scenario(duration=6.0, joystick=JoystickSchedule.constant(2.0, 0.0, 0.0))
    run = simulate(load_controller(path), scenario, RunOptions(tracker="qp"))
    assert_finite_log(run.log)
    assert run.summary["status"] in ("ok", "fell")
    if run.summary["status"] == "fell":
        assert run.summary["reason"]
    log = run.log
    assert np.count_nonzero(log["qp_active"] & ACTIVE_FRICTION) > 0  # visible in the log
    stance = log["stance_leg"] >= 0
    f = log["f_leg"][stance]
    assert np.all(np.abs(f[:, 0]) <= mu * f[:, 2] + 1e-6)
    assert np.all(np.abs(f[:, 1]) <= mu * f[:, 2] + 1e-6)


def test_cli_defaults_to_the_qp_and_logs_its_status(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "--speed", "1,0", "--duration", "2", "--out", str(out)]) == 0
    data = np.load(out / "log.npz")
    for key in ("qp_status", "qp_iterations", "f_contact", "qp_active"):
        assert data[key].shape[0] == 2000
    assert np.any(data["qp_status"] == 1)
    assert "(qp)" in capsys.readouterr().out


def test_unknown_robot_is_a_user_error(capsys):
    assert main(["run", "--robot", "no_such_robot", "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robot" in err[0] and "point_mass_biped" in err[0]


def test_template_mass_must_match_the_robot(tmp_path, capsys):
    text = PAPER.read_text().replace("mass = 50.0", "mass = 60.0", 1)
    path = tmp_path / "heavy.toml"
    path.write_text(text)
    assert main(["run", "--controller", str(path), "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "template.mass" in err[0] and "50 kg" in err[0]
    assert main(["run", "--controller", str(path), "--duration", "1", "--no-qp"]) == 0
