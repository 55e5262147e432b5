"""The compiled whole-body tick (bid_wbc.wbc.compiled, C++ through nanobind) against the Python
path, its reference: the recorded ticks of four multibody runs (biped3d hopping on two feet,
biped3d running at 2 m/s, the G1 and Bolt hopping; benchmarks/check_logs.py
``runs``) solved both ways, in order, each with its own warm starts.

Pinocchio's outputs (CoM, frame positions) are bit-identical; the QP arrays agree to rounding
(the cost's Gram sum runs in Eigen's order instead of OpenBLAS's), so the torques and contact
forces agree to 1e-8 of m g (median 1e-15, largest 3.2e-9) but not to the bit, on every tick
until the two ProxQP runs first take another number of iterations, and to 1e-9 on >= 90 % of
all ticks.  A closed-loop run with the compiled tick is bit-identical between
processes."""
from __future__ import annotations

import copy
import importlib.util
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from bid_wbc.errors import BidError, ConfigError
from bid_wbc.wbc import WbcSettings, compiled
from bid_wbc.wbc.multibody import MultibodyController

ROOT = Path(__file__).resolve().parents[1]
needs_compiled = pytest.mark.skipif(not compiled.AVAILABLE,
                                    reason=f"compiled tick: {compiled.unavailable_reason()}")
TOLERANCE = 1e-9
"""Largest difference of the torques [N m] and foot forces [N] between the two paths, relative to
the robot's weight m g [N] (and m g * 1 m [N m]: the QP's own units)."""


def _check_logs():
    spec = importlib.util.spec_from_file_location("check_logs", ROOT / "benchmarks" / "check_logs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


RUNS = ("biped3d_hop", "biped3d_run_2", "g1_hop", "bolt_hop")


@pytest.fixture(scope="module")
def recorded():
    """(run name, controller settings, robot, gravity, ticks) of each run, recorded with the
    Python path."""
    from bid_wbc.assembly import controller_robot, wbc_settings
    from bid_wbc.config import load_controller
    from bid_wbc.robot import load_robot

    check_logs = _check_logs()
    out = []
    use = compiled.use_compiled
    compiled.use_compiled = lambda setting: False  # record with the reference
    try:
        for name in RUNS:
            ticks = check_logs._recorded(name)
            controller_name, _, options = check_logs.runs()[name]
            controller = load_controller(controller_name)
            settings = wbc_settings(controller, False)
            robot = controller_robot(load_robot(options.robot), settings, controller)
            out.append((name, settings, robot, controller.template.gravity, ticks))
    finally:
        compiled.use_compiled = use
    return out


@needs_compiled
def test_the_compiled_tick_solves_the_recorded_ticks_as_the_python_path(recorded):
    """Per tick: Pinocchio's outputs to the bit, the QP arrays to rounding (H: the Gram sum's
    order; the others have been bit-identical), the torques and foot forces to 1e-8 of the
    robot's scales (m g [N], m g * 1 m [N m]; ten times ProxQP's eps_abs, the largest measured:
    3.2e-9 on G1) on every tick until the two paths' ProxQP first
    takes another number of iterations (a QP whose convergence test the rounding tips), and on
    at least 90 % of all ticks within 1e-9 (measured: 93-99 %), all within 2 % of m g: after such a tick the
    two warm-start histories hold two equally converged solutions of a QP whose internal forces
    between the contact points are determined by the 1e-9 regularisation only."""
    for name, settings, robot, gravity, ticks in recorded:
        python = MultibodyController(robot, replace(settings, compiled=False), gravity)
        fast = MultibodyController(robot, replace(settings, compiled=True), gravity)
        assert python.compiled is None and fast.compiled is not None
        scale = robot.mass * gravity
        kinds, errors, apart = set(), [], None
        for k, (q, v, command, *_) in enumerate(ticks):
            com_a, vel_a = python.observe(q, v)
            com_b, vel_b = fast.observe(q, v)
            assert com_a.tobytes() == com_b.tobytes(), (name, k)  # Pinocchio: the same code
            assert python.foot_positions().tobytes() == fast.foot_positions().tobytes()
            np.testing.assert_allclose(vel_b, vel_a, rtol=1e-12, atol=1e-12)
            a = python.solve(copy.deepcopy(command))
            b = fast.solve(copy.deepcopy(command))
            assert a.status == b.status, (name, k)
            if k % 10 == 0:  # the problems (a copy of the extension's arrays each time)
                pa, pb = python.last_problem, fast.last_problem
                for key in "HgAbClu":
                    x, y = getattr(pa, key), getattr(pb, key)
                    assert x.shape == y.shape and np.array_equal(np.isfinite(x), np.isfinite(y))
                    finite = np.isfinite(x)
                    assert np.all(np.abs(x[finite] - y[finite]) <= 1e-13 * np.maximum(
                        1.0, np.abs(x[finite]))), (name, k, key)
            kinds.add(len(command.stance_legs))
            if apart is None and a.iterations != b.iterations:
                apart = k
            error = max(np.abs(a.tau - b.tau).max(), np.abs(a.foot_force - b.foot_force).max())
            errors.append(error / scale)
            if apart is None:  # a few times ProxQP's own tolerance (eps_abs 1e-9 of m g)
                assert errors[-1] <= 10 * TOLERANCE, (name, k, errors[-1])
        errors = np.array(errors)
        within = float(np.mean(errors <= TOLERANCE))
        print(f"{name}: {len(ticks)} ticks, supports {sorted(kinds)}; within {TOLERANCE:g} of m g: "
              f"{100 * within:.2f} %, median {np.median(errors):.1e}, largest {errors.max():.1e}; "
              f"iteration counts first differ at tick {apart}")
        assert within >= 0.9 and errors.max() <= 2e-2, (name, within, errors.max())
        assert len(ticks) > 500 and 0 in kinds and kinds & {1, 2}


@needs_compiled
def test_the_compiled_problem_is_the_python_problem():
    """The QP arrays of one tick, built both ways (the inspection path of ``last_problem``)."""
    from bid_wbc.robot import load_robot
    from bid_wbc.wbc.multibody import FootCommand

    robot = load_robot("biped3d")
    q = robot.posture.copy()
    q[2] += 0.01
    v = 0.2 * np.random.default_rng(5).normal(size=robot.nv)
    command = FootCommand((0, 1), np.array([5.0, -3.0, 520.0]), np.array([0.004, 0.02]), {})
    problems = []
    for flag in (False, True):
        wbc = MultibodyController(robot, WbcSettings(compiled=flag, w_torso=1.0))
        wbc.observe(q, v)
        result = wbc.solve(command)
        problems.append((wbc.last_problem, result))
    (a, ra), (b, rb) = problems
    for key in "HgAbClu":
        x, y = getattr(a, key), getattr(b, key)
        assert x.shape == y.shape, key
        np.testing.assert_allclose(y, x, rtol=1e-13, atol=1e-13, err_msg=key)
    assert a.eq_labels == b.eq_labels and a.in_groups == b.in_groups
    assert ra.active == rb.active


def _controller_file(tmp_path, compiled_flag: bool) -> Path:
    text = (ROOT / "controllers" / "biped3d_hop.toml").read_text()
    assert "[wbc]" in text
    text = text.replace("[wbc]", f"[wbc]\ncompiled = {str(compiled_flag).lower()}", 1)
    path = tmp_path / f"hop_{compiled_flag}.toml"
    path.write_text(text)
    return path


def _run(controller: Path, out: Path, seed: int) -> dict:
    env = dict(os.environ, PYTHONHASHSEED=str(seed))
    proc = subprocess.run([sys.executable, "-m", "bid_wbc", "run", "--robot", "biped3d",
                           "--controller", str(controller), "--speed", "0,0", "--duration", "2",
                           "--out", str(out)], env=env, capture_output=True, text=True,
                          timeout=600, cwd=out.parent)
    assert proc.returncode == 0, proc.stderr
    with np.load(out / "log.npz") as log:
        return {key: log[key] for key in log.files}


@needs_compiled
def test_a_compiled_run_is_bit_identical_between_processes_and_close_to_the_python_run(tmp_path):
    """[wbc] compiled = true: two processes, other hash seeds (another heap layout), the same log
    to the bit; the Python path's run of the same hop stays close (the torques differ at 1e-11
    a tick, which the contacts amplify over a run: not to the bit)."""
    fast = _controller_file(tmp_path, True)
    a = _run(fast, tmp_path / "a", 1)
    b = _run(fast, tmp_path / "b", 7)
    assert set(a) == set(b)
    for key in a:
        assert a[key].tobytes() == b[key].tobytes(), key
    reference = _run(_controller_file(tmp_path, False), tmp_path / "python", 1)
    assert np.count_nonzero(np.diff(a["phase"]) != 0) >= 6  # it hopped
    assert not np.any(a["qp_status"] == 2)
    np.testing.assert_allclose(a["com_pos"][:200], reference["com_pos"][:200], atol=1e-4)


def test_the_setting_is_validated():
    assert WbcSettings.from_table({"compiled": True}).compiled is True
    assert WbcSettings.from_table({}).compiled is False  # the Python path by default
    with pytest.raises(ConfigError, match=r"wbc\.compiled"):
        WbcSettings.from_table({"compiled": "yes"})


def test_without_the_extension_the_python_path_runs_and_says_so_once(monkeypatch, capsys):
    from bid_wbc.robot import load_robot

    monkeypatch.setattr(compiled, "AVAILABLE", False)
    monkeypatch.setattr(compiled, "_REASON", "ImportError: test")
    monkeypatch.setattr(compiled, "_noted", False)
    robot = load_robot("biped3d")
    first = MultibodyController(robot, WbcSettings(compiled=True))
    second = MultibodyController(robot, WbcSettings(compiled=True))
    assert first.compiled is None and second.compiled is None
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "compiled whole-body tick is not available" in lines[0]
    assert MultibodyController(robot, WbcSettings(compiled=False)).compiled is None


@needs_compiled
def test_the_compiled_state_checks_its_input():
    from bid_wbc.robot import load_robot

    robot = load_robot("biped3d")
    wbc = MultibodyController(robot, WbcSettings(compiled=True))
    with pytest.raises(BidError, match="shape"):
        wbc.observe(np.zeros(3), np.zeros(robot.nv))
    q = robot.posture.copy()
    q[0] = np.nan
    with pytest.raises(BidError, match="not finite"):
        wbc.observe(q, np.zeros(robot.nv))


def _tilted_stance(roll: float):
    """biped3d in double support with its base rolled by ``roll`` [rad], and a stance command."""
    import pinocchio as pin

    from bid_wbc.robot import load_robot
    from bid_wbc.wbc.multibody import FootCommand

    robot = load_robot("biped3d")
    q = robot.posture.copy()
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(roll, 0.0, 0.0)).coeffs()
    v = 0.1 * np.random.default_rng(7).normal(size=robot.nv)
    command = FootCommand((0, 1), np.array([5.0, -3.0, 520.0]), np.array([0.05, 0.05]), {})
    return robot, q, v, command


BOUNDED = dict(w_torso=0.01, w_angular_momentum=5.0, angular_momentum_kp=300.0,
               angular_momentum_kd=60.0)


def test_the_angular_momentum_error_bound_clips_roll_and_pitch():
    """With ``angular_momentum_error_max`` the stance's angular-momentum target is
    kp I_G e_b - kd (L - I_G w_ref), e_b the torso's orientation error log3(R_ref R^T) with its
    roll and pitch clipped to the bound (computed here from Pinocchio's centroidal map)."""
    import pinocchio as pin

    robot, q, v, command = _tilted_stance(0.3)
    bound = 0.05
    wbc = MultibodyController(robot, WbcSettings(angular_momentum_error_max=bound, **BOUNDED))
    wbc.observe(q, v)
    wbc.solve(command)
    data = robot.model.createData()
    pin.computeCentroidalMap(robot.model, data, q)
    torso = robot.model.getFrameId(wbc.torso_frame)
    pin.framesForwardKinematics(robot.model, data, q)
    rotation = data.oMf[torso].rotation
    error = pin.log3(rotation.T)  # the reference: heading 0, upright
    assert abs(error[0]) > 0.25  # rolled 0.3 rad: the bound acts
    clipped = np.clip(error, -bound, bound)
    clipped[2] = error[2]
    inertia = data.Ag[3:, 3:6] @ rotation.T
    momentum = data.Ag[3:] @ v
    expected = 300.0 * inertia @ clipped - 60.0 * momentum
    np.testing.assert_allclose(wbc.angular.target, expected, rtol=1e-9, atol=1e-9)


@needs_compiled
def test_the_compiled_tick_bounds_the_angular_momentum_error_as_the_python_path():
    """The QP arrays of a tick whose torso is rolled past the bound, built both ways."""
    robot, q, v, command = _tilted_stance(0.3)
    problems = []
    for flag in (False, True):
        wbc = MultibodyController(robot, WbcSettings(compiled=flag, angular_momentum_error_max=0.05,
                                                     **BOUNDED))
        wbc.observe(q, v)
        wbc.solve(command)
        problems.append(wbc.last_problem)
    unbounded = MultibodyController(robot, WbcSettings(**BOUNDED))
    unbounded.observe(q, v)
    unbounded.solve(command)
    (a, b) = problems
    for key in "HgAbClu":
        np.testing.assert_allclose(getattr(b, key), getattr(a, key), rtol=1e-13, atol=1e-13,
                                   err_msg=key)
    assert not np.allclose(unbounded.last_problem.g, a.g)  # the bound changed the problem
