"""Whole-body QP: physics checked against independent numpy / Pinocchio computations."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from bid_wbc.errors import BidError, ConfigError
from bid_wbc.robot import load_robot
from bid_wbc.wbc import (FramePositionTask, NoSolutionFound, QpProblem, QpStatus, VariableLayout, WbcSettings,
                         WbcState, WholeBodyController, build_qp)

MASS, G = 50.0, 9.81
GRAVITY = np.array([0.0, 0.0, -G])


@pytest.fixture(scope="module")
def robot():
    return load_robot("point_mass_biped")


def unit(vector):
    return vector / np.linalg.norm(vector)


def random_stance(rng, max_lean=0.35):
    """A CoM above a foot, leg within ~20 deg of vertical, and a random CoM velocity."""
    foot = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), 0.0])
    com = foot + np.array([rng.uniform(-max_lean, max_lean), rng.uniform(-0.15, 0.15),
                           rng.uniform(0.8, 1.1)])
    return com, rng.normal(size=3), foot


# --------------------------------------------------------------------------- settings
def test_settings_defaults_and_validation():
    assert WbcSettings.from_table({}) == WbcSettings()
    settings = WbcSettings.from_table({"w_posture": 0.5, "max_iter": 50, "mu": 0.4,
                                       "strict": True}, "ctl.toml")
    assert (settings.w_posture, settings.max_iter, settings.mu, settings.strict) == \
        (0.5, 50, 0.4, True)
    for table, field in [({"w_posure": 1.0}, "wbc.w_posure"), ({"w_posture": -1.0}, "wbc.w_posture"),
                         ({"eps_abs": 0.0}, "wbc.eps_abs"), ({"max_iter": 2.5}, "wbc.max_iter"),
                         ({"mu": -0.1}, "wbc.mu"), ({"max_leg_force": 0}, "wbc.max_leg_force"),
                         ({"w_momentum": 0.0}, "wbc.w_momentum"), ({"strict": 1}, "wbc.strict")]:
        with pytest.raises(ConfigError) as info:
            WbcSettings.from_table(table, "ctl.toml")
        assert field in str(info.value), table


def test_documented_wbc_defaults_are_the_defaults():
    """docs/configuration.md's [wbc] table: every key of WbcSettings, each documented default
    the code's."""
    import dataclasses
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "configuration.md").read_text()
    section = text.split("### [wbc]", 1)[1].split("\n### ", 1)[0]
    documented = {}
    for row in re.findall(r"^\| (`[^|]+`) \| [^|]* \| ([^|]+) \|", section, flags=re.M):
        keys = re.findall(r"`(\w+)`", row[0])
        defaults = [d.strip() for d in row[1].split(",")]
        for key, default in zip(keys, defaults * len(keys) if len(defaults) == 1 else defaults):
            documented[key] = default
    defaults = WbcSettings()
    for field in dataclasses.fields(WbcSettings):
        if field.name in ("stance", "flight", "posture"):
            continue  # the sub-tables
        assert field.name in documented, field.name
        value, doc = getattr(defaults, field.name), documented[field.name].strip("`")
        if isinstance(value, bool):
            assert doc == str(value).lower(), field.name
        elif isinstance(value, (int, float)):
            assert float(doc.replace(",", "")) == value, field.name
        else:  # None: documented as "none" or the robot's own value
            assert value is None and doc in ("none", "the robot's"), field.name
    assert WbcSettings().with_strict().strict


# --------------------------------------------------------------------------- projection (29)
@pytest.mark.parametrize("gravity", [9.81, 3.71])
def test_leg_force_is_the_projection_when_no_inequality_binds(robot, gravity):
    rng = np.random.default_rng(7)
    wbc = WholeBodyController(robot, gravity=gravity)
    gravity_vector = np.array([0.0, 0.0, -gravity])
    for _ in range(200):
        com, vel, foot = random_stance(rng)
        u = unit(com - foot)
        f_leg_des = rng.normal(scale=[300.0, 100.0, 600.0]) + np.array([0.0, 0.0, 900.0])
        if not 1.0 < u @ f_leg_des < robot.max_leg_force:
            continue
        q, v = robot.state_from_com(com, vel)
        result = wbc.step(q, v, foot, f_leg_des + MASS * gravity_vector)
        projection = np.outer(u, u) @ f_leg_des                        # (29)
        assert result.status == QpStatus.SOLVED
        assert np.linalg.norm(result.f_contact - projection) <= 1e-6 * np.linalg.norm(f_leg_des)
        # Newton on the point mass: m a = f + m g
        np.testing.assert_allclose(result.v_dot, result.f_contact / MASS + gravity_vector,
                                   atol=1e-9 * gravity + 1e-12)
        np.testing.assert_allclose(result.leg_direction, u, atol=1e-12)
        assert result.active == ()
        assert result.tau.shape == (0,)


def test_flight_is_free_fall_without_a_qp(robot):
    wbc = WholeBodyController(robot, gravity=3.71)
    q, v = robot.state_from_com([0.0, 0.0, 1.2], [2.0, 0.0, 1.0])
    result = wbc.step(q, v, None, np.zeros(3))
    assert result.status == QpStatus.NO_CONTACT == 0 and result.iterations == 0
    np.testing.assert_allclose(result.v_dot, [0.0, 0.0, -3.71], atol=1e-12)
    np.testing.assert_array_equal(result.f_contact, np.zeros(3))
    assert wbc.solver.n_init == 0


# --------------------------------------------------------------------------- inequalities
def test_max_leg_force_clips_along_the_leg(robot):
    wbc = WholeBodyController(robot, WbcSettings(max_leg_force=800.0))
    rng = np.random.default_rng(3)
    for _ in range(20):
        com, vel, foot = random_stance(rng)
        u = unit(com - foot)
        f_leg_des = 2000.0 * u + rng.normal(scale=100.0, size=3)
        result = wbc.step(*robot.state_from_com(com, vel), foot, f_leg_des + MASS * GRAVITY)
        force = result.f_contact
        assert np.linalg.norm(force) <= 800.0 * (1 + 1e-7)
        assert np.linalg.norm(force - (u @ force) * u) <= 1e-6 * 800.0      # still along the leg
        np.testing.assert_allclose(force, 800.0 * u, rtol=0, atol=1e-6 * 800.0)
        assert result.force_limit_active and not result.friction_active


def test_small_mu_friction_binds_and_is_reported(robot):
    mu = 0.2
    wbc = WholeBodyController(robot, WbcSettings(mu=mu))
    foot = np.zeros(3)
    com = np.array([0.5, 0.1, 0.9])                    # leg leans ~30 deg: outside mu = 0.2
    u = unit(com - foot)
    f_leg_des = 1500.0 * u + np.array([50.0, 0.0, 0.0])
    projection = np.outer(u, u) @ f_leg_des
    assert abs(projection[0]) > mu * projection[2]     # the bare (29) would slip
    result = wbc.step(*robot.state_from_com(com, np.zeros(3)), foot, f_leg_des + MASS * GRAVITY)
    force = result.f_contact
    assert abs(force[0]) <= mu * force[2] + 1e-6 and abs(force[1]) <= mu * force[2] + 1e-6
    # a point foot cannot turn the force: friction leaves only the zero force
    assert np.linalg.norm(force) <= 1e-6 * 1500.0
    assert result.friction_active and result.status == QpStatus.SOLVED
    # a nearly vertical leg stays inside the same pyramid: the projection again
    com = np.array([0.05, 0.02, 0.95])
    u = unit(com - foot)
    f_leg_des = np.array([200.0, 10.0, 1200.0])
    result = wbc.step(*robot.state_from_com(com, np.zeros(3)), foot, f_leg_des + MASS * GRAVITY)
    np.testing.assert_allclose(result.f_contact, np.outer(u, u) @ f_leg_des, atol=1e-6 * 1200.0)
    assert not result.friction_active


def test_a_leg_that_would_pull_gives_zero_force(robot):
    wbc = WholeBodyController(robot)
    foot = np.array([0.1, 0.0, 0.0])
    com = np.array([0.3, 0.05, 0.9])
    u = unit(com - foot)
    f_leg_des = np.array([-400.0, 0.0, -300.0])        # points from the CoM towards the foot side
    assert u @ f_leg_des < 0                           # (29) alone would pull
    result = wbc.step(*robot.state_from_com(com, [1.0, 0.0, -1.0]), foot,
                      f_leg_des + MASS * GRAVITY)
    force = result.f_contact
    assert force @ (com - foot) >= -1e-9
    assert np.linalg.norm(force) <= 1e-6 * np.linalg.norm(f_leg_des)
    assert result.unilateral_active
    np.testing.assert_allclose(result.v_dot, GRAVITY + force / MASS, atol=1e-9)


# --------------------------------------------------------------------------- inspectable QP
def kkt_solve(problem: QpProblem) -> np.ndarray:
    """Independent solve of the equality-constrained QP (inequalities ignored)."""
    n, n_eq = problem.H.shape[0], problem.A.shape[0]
    kkt = np.block([[problem.H, problem.A.T], [problem.A, np.zeros((n_eq, n_eq))]])
    return np.linalg.solve(kkt, np.concatenate([-problem.g, problem.b]))[:n]


def test_build_qp_matches_an_independent_kkt_solve(robot):
    wbc = WholeBodyController(robot)
    rng = np.random.default_rng(11)
    for _ in range(10):
        com, vel, foot = random_stance(rng)
        f_com_des = np.array([150.0, -40.0, 1400.0]) + MASS * GRAVITY
        q, v = robot.state_from_com(com, vel)
        problem = wbc.build_qp(q, v, foot, f_com_des)
        assert (problem.H.shape, problem.A.shape, problem.C.shape) == ((6, 6), (5, 6), (5, 6))
        assert problem.eq_labels == ("dynamics:root",) * 3 + ("contact:left",) * 2
        x = kkt_solve(problem)
        assert np.all(problem.C @ x <= problem.u + 1e-9) and np.all(problem.C @ x >= problem.l - 1e-9)
        x_phys = problem.layout.to_physical(x)
        v_dot, force = x_phys[problem.layout.vdot], x_phys[problem.layout.forces]
        np.testing.assert_allclose(MASS * v_dot, force + MASS * GRAVITY, atol=1e-8)
        result = wbc.step(q, v, foot, f_com_des)
        np.testing.assert_allclose(result.f_contact, force, atol=1e-6 * 1400.0)
        np.testing.assert_allclose(result.v_dot, v_dot, atol=1e-6 * G)
        # the module-level build_qp gives the same problem
        state = WbcState(robot, wbc.model)
        state.register_frame("base")
        state.update(q, v)
        contact = wbc.contacts["left"]
        layout = VariableLayout(3, ("left",), 0, G, MASS * G, MASS * G)
        tasks = [wbc.regularisation, wbc.momentum_task]
        again = build_qp(state, tasks, [contact], layout)
        for name in ("H", "g", "A", "b", "C", "l", "u"):
            np.testing.assert_allclose(getattr(again, name), getattr(problem, name), atol=1e-14)


def test_solver_is_initialised_once_across_stances_and_flights(robot):
    wbc = WholeBodyController(robot)
    rng = np.random.default_rng(5)
    for stance in range(6):
        leg = ("left", "right")[stance % 2]
        com, vel, foot = random_stance(rng)
        for _ in range(5):
            result = wbc.step(*robot.state_from_com(com, vel), foot,
                              [0.0, 0.0, 1000.0], stance_leg=leg)
            assert result.status == QpStatus.SOLVED
        wbc.step(*robot.state_from_com(com, vel), None, MASS * GRAVITY)
    assert wbc.solver.n_init == 1


# --------------------------------------------------------------------------- failures
def test_iteration_limit_gives_fallback_or_no_solution_found(robot):
    com, foot = np.array([0.2, 0.05, 0.95]), np.zeros(3)
    u = unit(com - foot)
    f_leg_des = np.array([300.0, 0.0, 1500.0])
    q, v = robot.state_from_com(com, [2.0, 0.0, -0.5])
    settings = WbcSettings(max_iter=1, eps_abs=1e-12)
    strict = WholeBodyController(robot, settings, strict=True)
    with pytest.raises(NoSolutionFound) as info:
        strict.step(q, v, foot, f_leg_des + MASS * GRAVITY)
    problem = info.value.problem
    assert isinstance(problem, QpProblem) and "MAX_ITER" in info.value.status
    expected = strict.build_qp(q, v, foot, f_leg_des + MASS * GRAVITY)
    np.testing.assert_array_equal(problem.A, expected.A)
    np.testing.assert_array_equal(problem.g, expected.g)
    lenient = WholeBodyController(robot, settings)
    result = lenient.step(q, v, foot, f_leg_des + MASS * GRAVITY)
    assert result.status == QpStatus.FALLBACK == 2
    np.testing.assert_allclose(result.f_contact, (u @ f_leg_des) * u, atol=1e-9)  # clipped (29)
    np.testing.assert_allclose(result.v_dot, result.f_contact / MASS + GRAVITY, atol=1e-9)


PENDULUM_URDF = """<?xml version="1.0"?>
<robot name="pendulum">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0.5 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial>
  </link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="50" velocity="10"/></joint>
  <link name="tip"/>
  <joint name="tip_fixed" type="fixed"><parent link="arm"/><child link="tip"/>
    <origin xyz="1 0 0"/></joint>
</robot>
"""

RIGID_TOML = """urdf = "robot.urdf"
root_joint = "{root}"
[contact]
model = "rigid_point_foot"
foot_frames = {{ left = "{foot}", right = "{foot}" }}
mu = 1.0
max_leg_force = 5000.0
"""


def write_rigid_robot(tmp_path, urdf, root, foot):
    (tmp_path / "robot.urdf").write_text(urdf)
    (tmp_path / "robot.toml").write_text(RIGID_TOML.format(root=root, foot=foot))
    return load_robot(tmp_path / "robot.toml")


def test_infeasible_contact_raises_with_the_problem(tmp_path):
    # a swinging 1-DOF pendulum cannot keep its tip still: J qdd = -Jdot v has no solution
    robot = write_rigid_robot(tmp_path, PENDULUM_URDF, "fixed", "tip")
    q, v = np.array([0.3]), np.array([2.0])
    strict = WholeBodyController(robot, WbcSettings(max_iter=200), strict=True)
    with pytest.raises(NoSolutionFound) as info:
        strict.step(q, v, np.zeros(3), np.zeros(3), stance_leg="left")
    assert info.value.problem.layout.contacts == ("left",)
    lenient = WholeBodyController(robot, WbcSettings(max_iter=200))
    result = lenient.step(q, v, np.zeros(3), np.zeros(3), stance_leg="left")
    assert result.status == QpStatus.FALLBACK
    # fallback: no contact force, no torque -> the free pendulum's acceleration (ABA)
    np.testing.assert_allclose(result.v_dot, pin.aba(robot.model, robot.new_data(), q, v,
                                                     np.zeros(1)), atol=1e-9)
    assert np.all(np.isfinite(result.v_dot)) and not np.any(result.f_contact)


POGO_URDF = """<?xml version="1.0"?>
<robot name="pogo">
  <link name="base"><inertial><mass value="40.0"/>
    <inertia ixx="1.0" ixy="0" ixz="0" iyy="1.2" iyz="0" izz="0.8"/></inertial></link>
  <link name="shank"><inertial><origin xyz="0 0 -0.5"/><mass value="2.0"/>
    <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.01"/></inertial></link>
  <joint name="leg" type="prismatic"><parent link="base"/><child link="shank"/>
    <axis xyz="0 0 1"/><limit lower="-0.5" upper="0.5" effort="3000" velocity="10"/></joint>
  <link name="foot"/>
  <joint name="foot_fixed" type="fixed"><parent link="shank"/><child link="foot"/>
    <origin xyz="0 0 -1.0"/></joint>
</robot>
"""


def test_multibody_rigid_contact_satisfies_dynamics_and_keeps_the_foot_still(tmp_path):
    robot = write_rigid_robot(tmp_path, POGO_URDF, "free_flyer", "foot")
    assert robot.n_actuated == 1 and robot.torque_limits[0] == 3000.0
    wbc = WholeBodyController(robot)
    model, data = robot.model, robot.new_data()
    q = pin.neutral(model)
    q[2] = 1.0
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.05, -0.08, 0.1)).coeffs()
    v = np.array([0.5, -0.1, 0.2, 0.3, -0.2, 0.1, 0.4])
    result = wbc.step(q, v, np.zeros(3), [20.0, 0.0, 42.0 * G + 200.0], stance_leg="left")
    assert result.status == QpStatus.SOLVED
    foot = model.getFrameId("foot")
    jacobian = pin.computeFrameJacobian(model, data, q, foot, pin.LOCAL_WORLD_ALIGNED)[:3]
    # inverse dynamics (RNEA) = S^T tau + J^T f
    generalized = jacobian.T @ result.f_contact
    generalized[6:] += result.tau
    np.testing.assert_allclose(pin.rnea(model, data, q, v, result.v_dot), generalized, atol=1e-5)
    # the foot does not accelerate: finite difference of its velocity along (v, v_dot)
    def foot_velocity(q_, v_):
        pin.forwardKinematics(model, data, q_, v_)
        return pin.getFrameVelocity(model, data, foot, pin.LOCAL_WORLD_ALIGNED).linear
    dt = 1e-6
    acceleration = (foot_velocity(pin.integrate(model, q, v * dt), v + result.v_dot * dt)
                    - foot_velocity(q, v)) / dt
    np.testing.assert_allclose(acceleration, 0.0, atol=1e-4)
    assert abs(result.f_contact[0]) <= result.f_contact[2] + 1e-6


def test_swing_foot_task_residual_matches_finite_differences(tmp_path):
    robot = write_rigid_robot(tmp_path, POGO_URDF, "free_flyer", "foot")
    model, data = robot.model, robot.new_data()
    rng = np.random.default_rng(4)
    q = pin.integrate(model, pin.neutral(model), 0.2 * rng.normal(size=model.nv))
    v = rng.normal(size=model.nv)
    v_dot = rng.normal(size=model.nv)
    state = WbcState(robot)
    state.register_frame("foot", derivatives=True)
    state.update(q, v)
    task = FramePositionTask("foot", 1.0, kp=100.0, kd=20.0)
    target = (np.array([0.1, 0.0, 0.05]), np.array([0.0, 0.2, 0.0]), np.array([0.0, 0.0, 1.0]))
    task.set_reference(*target)
    layout = VariableLayout(model.nv, (), robot.n_actuated, G, 42.0 * G, 42.0 * G)
    A, b = task.compute(state, layout)
    x = np.zeros(layout.n)
    x[layout.vdot] = v_dot
    foot = model.getFrameId("foot")

    def foot_kinematics(q_, v_):
        pin.forwardKinematics(model, data, q_, v_)
        pin.updateFramePlacements(model, data)
        return (data.oMf[foot].translation.copy(),
                pin.getFrameVelocity(model, data, foot, pin.LOCAL_WORLD_ALIGNED).linear.copy())

    position, velocity = foot_kinematics(q, v)
    dt = 1e-6
    _, velocity_next = foot_kinematics(pin.integrate(model, q, v * dt), v + v_dot * dt)
    acceleration = (velocity_next - velocity) / dt
    desired = target[2] + 100.0 * (target[0] - position) + 20.0 * (target[1] - velocity)
    np.testing.assert_allclose(A @ x - b, acceleration - desired, atol=1e-4)


def test_multibody_flight_solves_the_qp_with_torques_only(tmp_path):
    robot = write_rigid_robot(tmp_path, POGO_URDF, "free_flyer", "foot")
    wbc = WholeBodyController(robot)
    model, data = robot.model, robot.new_data()
    q = pin.neutral(model)
    q[2] = 1.5
    v = np.zeros(model.nv)
    v[6] = 0.3
    targets = {"left": (np.array([0.0, 0.0, 0.3]), np.zeros(3), np.zeros(3))}
    result = wbc.step(q, v, None, 42.0 * GRAVITY, swing_targets=targets)
    assert result.status == QpStatus.SOLVED and not np.any(result.f_contact)
    generalized = np.zeros(model.nv)
    generalized[6:] = result.tau
    np.testing.assert_allclose(pin.rnea(model, data, q, v, result.v_dot), generalized, atol=1e-5)
    # no contact: the CoM falls freely whatever the torques
    pin.computeCentroidalMapTimeVariation(model, data, q, v)
    com_acceleration = (data.Ag[:3] @ result.v_dot + data.dAg[:3] @ v) / 42.0
    np.testing.assert_allclose(com_acceleration, GRAVITY, atol=1e-6)


# --------------------------------------------------------------------------- robustness
def test_outputs_stay_finite_over_odd_inputs(robot):
    wbc = WholeBodyController(robot)
    rng = np.random.default_rng(2)
    cases = [(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3)),      # zero force demand
             (np.array([0.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 1e4])),  # zero-length leg
             (np.array([5.0, 0.0, 0.1]), np.zeros(3), np.array([1e5, 0.0, 1e5])),  # flat leg
             (np.array([0.0, 0.0, 1.0]), None, np.zeros(3))]                     # flight
    for _ in range(50):
        com, vel, foot = random_stance(rng, max_lean=2.0)
        cases.append((com, foot, rng.normal(scale=3000.0, size=3)))
    for com, foot, f_com_des in cases:
        result = wbc.step(*robot.state_from_com(com, rng.normal(size=3)), foot, f_com_des)
        for value in (result.v_dot, result.f_contact, result.tau):
            assert np.all(np.isfinite(value))
        assert np.linalg.norm(result.f_contact) <= robot.max_leg_force * (1 + 1e-6)
        assert result.status in (QpStatus.SOLVED, QpStatus.NO_CONTACT)
    with pytest.raises(BidError):
        wbc.step(np.array([0.0, 0.0, np.nan]), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(BidError):
        wbc.step(np.zeros(3), np.zeros(3), np.zeros(3), [1.0, 2.0])


def test_benchmark_sequence_is_solved_without_reinitialising():
    from bid_wbc.wbc.benchmark import bench_qp, stance_sequence

    forces = np.array([f for *_, f, _ in stance_sequence(150)]) - MASS * GRAVITY
    assert 1990.0 < forces[:, 2].max() <= 2000.0 and 290.0 < np.abs(forces[:, 0]).max() <= 300.0
    figures = bench_qp(320)  # timings are not asserted (benchmarks/bench_qp.py reports them)
    assert figures["solved_fraction"] == 1.0 and figures["n_init"] == 1
