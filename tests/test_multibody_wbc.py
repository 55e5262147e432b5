"""The whole-body QP for robots with feet, checked against independent computations:
Pinocchio's own frame Jacobians and inverse dynamics, finite differences of the feet's and the
CoM's motion, and finite differences of the swing spline."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from bid_wbc.errors import ConfigError
from bid_wbc.robot import load_robot
from bid_wbc.template.swing import swing_position, swing_state, swing_values
from bid_wbc.wbc import QpStatus, VariableLayout, WbcSettings
from bid_wbc.wbc.multibody import FootCommand, MultibodyController, SwingReference

G = 9.81


@pytest.fixture(scope="module")
def biped():
    return load_robot("biped3d")


def standing_state(robot, rng):
    q = robot.posture.copy()
    q[:3] = [0.02, -0.01, 1.0]
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.03, -0.05, 0.1)).coeffs()
    v = 0.3 * rng.normal(size=robot.nv)
    return q, v


def test_corner_jacobians_from_the_sole_are_pinocchios(biped):
    rng = np.random.default_rng(1)
    controller = MultibodyController(biped)
    q, v = standing_state(biped, rng)
    controller.observe(q, v)
    layout = VariableLayout(biped.nv, ("left",), biped.n_actuated, G, 50 * G, 50 * G,
                            contact_points=(4,))
    data = biped.model.createData()
    for leg in (0, 1):
        rows = controller.feet[leg].compute(controller.state, layout)
        for i, name in enumerate(biped.contact_frames[leg]):
            expected = pin.computeFrameJacobian(biped.model, data, q, biped.model.getFrameId(name),
                                                pin.LOCAL_WORLD_ALIGNED)[:3]
            np.testing.assert_allclose(rows.jacobian[3 * i:3 * i + 3], expected, atol=1e-12)


def test_double_support_solution_obeys_the_dynamics_and_holds_the_feet(biped):
    rng = np.random.default_rng(2)
    # with both feet fixed, the CoM and the torso's rotation determine the motion: with only
    # those two tasks (no posture, no angular-momentum task) both can hold exactly
    settings = WbcSettings(w_torso=1.0, w_angular_momentum=0.0, w_posture=0.0,
                           contact_damping=0.0, reg_acceleration=1e-10, reg_force=1e-10,
                           reg_torque=1e-10)
    controller = MultibodyController(biped, settings, gravity=G)
    q, v = standing_state(biped, rng)
    controller.observe(q, v)
    f_com_des = np.array([15.0, -10.0, 50 * G + 120.0])
    command = FootCommand((0, 1), f_com_des, np.array([1.0, 1.0]), {}, heading=0.1)
    result = controller.solve(command)
    assert result.status == QpStatus.SOLVED
    model, data = biped.model, biped.model.createData()
    # inverse dynamics: RNEA(q, v, v_dot) = S^T tau + sum_i J_i^T f_i over the 8 corners
    problem = controller.last_problem
    x = problem.layout.to_physical(controller.solver._solvers[
        (len(problem.H), len(problem.A), len(problem.C))].results.x)
    forces = x[problem.layout.forces].reshape(-1, 3)
    generalized = np.zeros(biped.nv)
    generalized[6:] = result.tau
    corners = [name for leg in (0, 1) for name in biped.contact_frames[leg]]
    for name, force in zip(corners, forces):
        J = pin.computeFrameJacobian(model, data, q, model.getFrameId(name),
                                     pin.LOCAL_WORLD_ALIGNED)[:3]
        generalized += J.T @ force
        assert force[2] >= -1e-6
        assert abs(force[0]) <= 0.8 * force[2] + 1e-6 and abs(force[1]) <= 0.8 * force[2] + 1e-6
    np.testing.assert_allclose(pin.rnea(model, data, q, v, result.v_dot), generalized, atol=1e-4)
    np.testing.assert_allclose(result.foot_force.sum(axis=0), forces.sum(axis=0), atol=1e-9)

    # finite differences along (v, v_dot): the soles do not accelerate (no damping), and the
    # CoM accelerates with the commanded force (the rates of momentum are feasible here)
    def sole_twists(q_, v_):
        pin.forwardKinematics(model, data, q_, v_)
        pin.updateFramePlacements(model, data)
        return np.concatenate([pin.getFrameVelocity(model, data, model.getFrameId(f),
                                                    pin.LOCAL_WORLD_ALIGNED).vector
                               for f in biped.foot_frames])

    def com_velocity(q_, v_):
        pin.centerOfMass(model, data, q_, v_)
        return data.vcom[0].copy()

    h = 1e-6
    q1, v1 = pin.integrate(model, q, v * h), v + result.v_dot * h
    np.testing.assert_allclose((sole_twists(q1, v1) - sole_twists(q, v)) / h, 0.0, atol=2e-3)
    com_acc = (com_velocity(q1, v1) - com_velocity(q, v)) / h
    np.testing.assert_allclose(50.0 * com_acc, f_com_des, atol=0.5)  # F_CoM,des is the net force


def test_a_new_contact_ramps_its_force_limit(biped):
    rng = np.random.default_rng(3)
    controller = MultibodyController(biped, WbcSettings(contact_ramp_time=0.01), gravity=G)
    q, v = standing_state(biped, rng)
    controller.observe(q, v)
    heavy = np.array([0.0, 0.0, 3 * 50 * G])
    early = controller.solve(FootCommand((0,), heavy, np.array([0.002, 0.0]), {}))
    assert early.foot_force[0, 2] <= 0.2 * biped.max_leg_force + 1e-3
    controller.observe(q, v)
    late = controller.solve(FootCommand((0,), heavy, np.array([0.02, 0.0]), {}))
    assert late.foot_force[0, 2] > early.foot_force[0, 2]


def test_swing_references_track_the_spline(biped):
    """In flight the swing foot's acceleration follows the PD on the spline's analytic
    velocity and acceleration."""
    rng = np.random.default_rng(4)
    controller = MultibodyController(biped, WbcSettings(w_swing_foot=100.0), gravity=G)
    q, v = standing_state(biped, rng)
    controller.observe(q, v)
    sole = controller.state.frame_position(biped.foot_frames[1]).copy()
    reference = SwingReference(sole + [0.05, 0.0, 0.02], np.array([0.3, 0.0, 0.1]),
                               np.array([1.0, 0.0, -2.0]))
    result = controller.solve(FootCommand((0,), np.array([0.0, 0.0, 50 * G]), np.ones(2),
                                          {1: reference}))
    frame = controller.swing_position[1]
    desired = (reference.acceleration + frame.kp * (reference.position - sole)
               + frame.kd * (reference.velocity - controller.state.frame_velocity(frame.frame)))
    model, data = biped.model, biped.model.createData()
    fid = model.getFrameId(biped.foot_frames[1])
    pin.forwardKinematics(model, data, q, v, result.v_dot)
    acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear
    np.testing.assert_allclose(acc, desired, rtol=0.02, atol=0.05 * np.abs(desired).max())


def test_swing_state_derivatives_are_the_splines():
    lift, target = np.array([0.1, 0.2, 0.0]), np.array([0.5, 0.1, 0.0])
    t_lift, t_land, h = 1.0, 1.3, 0.12
    for t in (1.05, 1.15, 1.27):
        pos, vel, acc = swing_state(lift, target, t_lift, t_land, t, h)
        np.testing.assert_allclose(pos, swing_position(lift, target, t_lift, t_land, t, h))
        dt = 1e-6
        plus = swing_position(lift, target, t_lift, t_land, t + dt, h)
        minus = swing_position(lift, target, t_lift, t_land, t - dt, h)
        np.testing.assert_allclose(vel, (plus - minus) / (2 * dt), atol=1e-6)
        np.testing.assert_allclose(acc, (plus - 2 * pos + minus) / dt ** 2, atol=2e-3)
    _, vel, acc = swing_state(lift, target, t_lift, t_land, 1.4, h)
    assert not vel.any() and not acc.any()


def test_a_landing_speed_lands_the_swing_going_down():
    """``swing_values(..., landing_speed=V)``: the paper's spline plus V T s^4 (1 - s) on the
    height (T the swing time): the same at lift-off and landing, velocity -V (down) at the
    landing instead of 0, never below the paper's spline, the velocity and acceleration the
    position's derivatives (central differences)."""
    lift, target = np.array([0.1, 0.2, 0.3]), np.array([0.5, 0.1, 0.4])
    t_lift, t_land, h, speed = 1.0, 1.3, 0.12, 0.25

    def values(t, v=speed):
        return [np.array(x) for x in swing_values(lift, target, t_lift, t_land, t, h, v)]
    for t in (t_lift, t_land):
        np.testing.assert_allclose(values(t)[0], values(t, 0.0)[0], atol=1e-15)
    eps = 1e-7
    _, vel_end, _ = values(t_land - eps)
    assert vel_end[2] == pytest.approx(swing_state(lift, target, t_lift, t_land, t_land - eps,
                                                   h)[1][2] - speed, abs=1e-5)
    assert vel_end[2] < -0.2
    for t in np.linspace(t_lift + 0.01, t_land - 0.01, 9):
        pos, vel, acc = values(t)
        s = (t - t_lift) / (t_land - t_lift)
        paper = values(t, 0.0)[0]
        assert pos[2] - paper[2] == pytest.approx(speed * 0.3 * s**4 * (1 - s), abs=1e-12)
        np.testing.assert_array_equal(pos[:2], paper[:2])
        dt = 1e-6
        plus, minus = values(t + dt)[0], values(t - dt)[0]
        np.testing.assert_allclose(vel, (plus - minus) / (2 * dt), atol=1e-6)
        np.testing.assert_allclose(acc, (plus - 2 * pos + minus) / dt ** 2, atol=2e-3)


def test_a_delayed_horizontal_blend_rises_first():
    """``swing_values(..., delay=d)``: x and y wait until s = d, then follow the blend over the
    rest of the swing, the height unchanged; the velocity and acceleration are the position's
    derivatives; lift-off and landing are the paper's."""
    lift, target = np.array([0.1, 0.2, 0.0]), np.array([0.7, 0.1, 0.3])
    t_lift, t_land, h, d = 1.0, 1.3, 0.3, 0.3

    def values(t, delay=d):
        return [np.array(x) for x in swing_values(lift, target, t_lift, t_land, t, h, 0.0, (delay, 1.0))]
    for t in (t_lift, t_land):
        np.testing.assert_array_equal(values(t)[0], values(t, 0.0)[0])
    early = values(t_lift + 0.05)  # s = 0.17 < d: the foot only rises
    np.testing.assert_array_equal(early[0][:2], lift[:2])
    assert early[0][2] == values(t_lift + 0.05, 0.0)[0][2] > 0.0
    assert not early[1][:2].any() and not early[2][:2].any()
    for t in np.linspace(t_lift + 0.01, t_land - 0.01, 11):
        pos, vel, acc = values(t)
        dt = 1e-6
        plus, minus = values(t + dt)[0], values(t - dt)[0]
        np.testing.assert_allclose(vel, (plus - minus) / (2 * dt), atol=1e-6)
        np.testing.assert_allclose(acc, (plus - 2 * pos + minus) / dt ** 2, atol=5e-3)
    # a window ending early: over the target before it comes down
    late = [np.array(x) for x in swing_values(lift, target, t_lift, t_land, t_lift + 0.25, h,
                                              0.0, (0.0, 0.7))]
    np.testing.assert_array_equal(late[0][:2], target[:2])
    assert not late[1][:2].any() and late[1][2] < 0.0
    for t in np.linspace(t_lift + 0.01, t_land - 0.01, 11):
        def pos_at(tt):
            return np.array(swing_values(lift, target, t_lift, t_land, tt, h, 0.0, (0.0, 0.7))[0])
        vel = np.array(swing_values(lift, target, t_lift, t_land, t, h, 0.0, (0.0, 0.7))[1])
        np.testing.assert_allclose(vel, (pos_at(t + 1e-6) - pos_at(t - 1e-6)) / 2e-6, atol=1e-6)


def test_per_phase_weights():
    settings = WbcSettings.from_table({"w_torso": 1.0, "flight": {"w_torso": 0.01},
                                       "stance": {"w_posture": 1e-4}})
    assert settings.weight("w_torso", "stance") == 1.0
    assert settings.weight("w_torso", "flight") == 0.01
    assert settings.weight("w_posture", "stance") == 1e-4
    assert settings.weight("w_posture", "flight") == settings.w_posture
    for table, field in [({"flight": {"w_torsoo": 1.0}}, "wbc.flight.w_torsoo"),
                         ({"stance": {"w_torso": -1.0}}, "wbc.stance.w_torso"),
                         ({"stance": 3}, "wbc.stance")]:
        with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
            WbcSettings.from_table(table, "ctl.toml")
