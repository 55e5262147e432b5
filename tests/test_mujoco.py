"""MuJoCo plant built from the same URDF as the Pinocchio model: both must describe the same
physics (masses, CoM, mass matrix, dynamics, frame velocities) and the plant's sensors must obey
the momentum balance."""
from __future__ import annotations

import shutil
import struct

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from bid_wbc.errors import ConfigError
from bid_wbc.resources import data_dir
from bid_wbc.robot import load_robot
from bid_wbc.sim import Measurement, MujocoPlant, StateMap, build_mujoco_model

ROBOTS = ("biped3d", "biped3d_point")
G = 9.81


@pytest.fixture(scope="module", params=ROBOTS)
def setup(request):
    robot = load_robot(request.param)
    model, substeps = build_mujoco_model(robot, robot.mujoco.timestep)
    return robot, model, StateMap(robot, model)


def random_state(robot, rng, height=1.5):
    """A configuration within the joint limits (random base orientation) and a random velocity."""
    lower = robot.model.lowerPositionLimit.copy()
    upper = robot.model.upperPositionLimit.copy()
    lower[:3], upper[:3] = [-1.0, -1.0, height], [1.0, 1.0, height + 0.5]
    q = pin.randomConfiguration(robot.model, lower, upper)
    return q, rng.normal(size=robot.nv)


def mujoco_data(model, state_map, q, v):
    data = mujoco.MjData(model)
    state_map.to_mujoco(q, v, data.qpos, data.qvel)
    mujoco.mj_forward(model, data)
    return data


def test_masses_and_inertias_agree_body_by_body(setup):
    robot, model, _ = setup
    assert model.body_mass.sum() == pytest.approx(robot.mass, rel=1e-12)
    for j in range(1, robot.model.njoints):
        link = robot.root_link if j == 1 else next(
            f.name for f in robot.model.frames
            if f.type == pin.FrameType.BODY and f.parentJoint == j
            and robot.model.frames[f.parentFrame].name == robot.model.names[j])
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link)
        inertia = robot.model.inertias[j]
        assert model.body_mass[body] == pytest.approx(inertia.mass, rel=1e-12)
        np.testing.assert_allclose(np.sort(model.body_inertia[body]),
                                   np.sort(np.linalg.eigvalsh(inertia.inertia)), rtol=1e-9)
    # the massless foot frames are bodies of their own without mass (fusestatic off)
    for foot in robot.foot_frames:
        assert model.body_mass[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, foot)] == 0.0


def test_only_the_feet_collide_with_the_floor(setup):
    robot, model, _ = setup
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    feet = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link) for link in robot.foot_links}
    colliding = [g for g in range(model.ngeom) if g != floor and model.geom_contype[g]]
    assert colliding and {model.geom_bodyid[g] for g in colliding} == feet
    assert len(colliding) == 2 * len(robot.contact_points[0])
    assert not any(model.geom_conaffinity[g] for g in range(model.ngeom) if g != floor)
    for g in colliding:
        assert model.geom_condim[g] == 3
        assert model.geom_friction[g][0] == robot.mujoco.friction
        np.testing.assert_allclose(model.geom_solref[g], robot.mujoco.solref)
        np.testing.assert_allclose(model.geom_solimp[g][:3], robot.mujoco.solimp)
    assert model.opt.timestep == robot.mujoco.timestep
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    cones = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
    assert model.opt.cone == cones[robot.mujoco.cone]
    assert model.opt.impratio == robot.mujoco.impratio


def test_actuators_follow_pinocchio_order_and_limits(setup):
    robot, model, _ = setup
    assert model.nu == robot.n_actuated
    for i, (joint, limit) in enumerate(zip(robot.actuated_joints, robot.torque_limits)):
        assert model.joint(model.actuator_trnid[i, 0]).name == joint
        np.testing.assert_array_equal(model.actuator_ctrlrange[i], [-limit, limit])
        assert model.actuator_gear[i, 0] == 1.0


def test_state_mapping_round_trips_both_ways(setup):
    robot, model, state_map = setup
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, v = random_state(robot, rng)
        qpos, qvel = state_map.to_mujoco(q, v)
        q2, v2 = state_map.to_pinocchio(qpos, qvel)
        np.testing.assert_allclose(q2, q, atol=1e-15)
        np.testing.assert_allclose(v2, v, atol=1e-14)
        qpos2, qvel2 = state_map.to_mujoco(q2, v2)
        np.testing.assert_allclose(qpos2, qpos, atol=1e-15)
        np.testing.assert_allclose(qvel2, qvel, atol=1e-14)
    # MuJoCo -> Pinocchio -> MuJoCo from a random MuJoCo state
    qpos = np.zeros(model.nq)
    q, _ = random_state(robot, rng)
    qpos[:], _ = state_map.to_mujoco(q, np.zeros(robot.nv))
    qvel = rng.normal(size=model.nv)
    qpos2, qvel2 = state_map.to_mujoco(*state_map.to_pinocchio(qpos, qvel))
    np.testing.assert_allclose(qpos2, qpos, atol=1e-15)
    np.testing.assert_allclose(qvel2, qvel, atol=1e-14)


def test_com_and_mass_matrix_agree(setup):
    robot, model, state_map = setup
    rng = np.random.default_rng(2)
    pin_data = robot.new_data()
    for _ in range(5):
        q, v = random_state(robot, rng)
        data = mujoco_data(model, state_map, q, v)
        root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.root_link)
        np.testing.assert_allclose(data.subtree_com[root], pin.centerOfMass(robot.model, pin_data, q),
                                   rtol=1e-9, atol=1e-12)
        mass_mj = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, mass_mj)
        mass_pin = pin.crba(robot.model, pin_data, q)
        mass_pin = np.triu(mass_pin) + np.triu(mass_pin, 1).T
        transform = state_map.velocity_matrix(data.qpos)  # v = T qvel
        np.testing.assert_allclose(transform @ data.qvel, v, atol=1e-12)
        scale = np.abs(mass_mj).max()
        assert np.abs(transform.T @ mass_pin @ transform - mass_mj).max() <= 1e-6 * scale
        # kinetic energy both ways
        assert 0.5 * v @ mass_pin @ v == pytest.approx(0.5 * data.qvel @ mass_mj @ data.qvel,
                                                       rel=1e-9)


def test_forward_dynamics_agree(setup):
    # in flight, no contact: MuJoCo's qacc mapped to Pinocchio's v_dot equals ABA
    robot, model, state_map = setup
    rng = np.random.default_rng(3)
    pin_data = robot.new_data()
    for _ in range(3):
        q, v = random_state(robot, rng, height=3.0)
        v *= 0.3
        tau = rng.uniform(-0.5, 0.5, robot.n_actuated) * robot.torque_limits
        data = mujoco.MjData(model)
        state_map.to_mujoco(q, v, data.qpos, data.qvel)
        data.ctrl[:] = tau
        mujoco.mj_forward(model, data)
        assert data.ncon == 0
        a_pin = pin.aba(robot.model, pin_data, q, v, np.concatenate([np.zeros(6), tau]))
        # d/dt (R^T p_dot) = R^T p_ddot - omega x v_lin; the rest maps one to one
        _, a_mj = state_map.to_pinocchio(data.qpos, data.qacc)
        a_mj[0:3] -= np.cross(v[3:6], v[0:3])
        np.testing.assert_allclose(a_mj, a_pin, rtol=1e-6, atol=1e-6 * np.abs(a_pin).max())


def test_foot_frame_velocity_agrees(setup):
    robot, model, state_map = setup
    rng = np.random.default_rng(4)
    pin_data = robot.new_data()
    for _ in range(3):
        q, v = random_state(robot, rng)
        data = mujoco_data(model, state_map, q, v)
        pin.forwardKinematics(robot.model, pin_data, q, v)
        pin.updateFramePlacements(robot.model, pin_data)
        for foot in robot.foot_frames:
            frame = robot.model.getFrameId(foot)
            twist = pin.getFrameVelocity(robot.model, pin_data, frame, pin.LOCAL_WORLD_ALIGNED)
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, foot)
            np.testing.assert_allclose(data.xpos[body], pin_data.oMf[frame].translation,
                                       atol=1e-12)
            velocity = np.zeros(6)  # [angular, linear] at the body frame, world axes
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, body, velocity, 0)
            np.testing.assert_allclose(velocity[3:], twist.linear, atol=1e-10)
            np.testing.assert_allclose(velocity[:3], twist.angular, atol=1e-10)
            # finite difference of MuJoCo's body position
            h = 1e-7
            shifted = mujoco.MjData(model)
            shifted.qpos[:] = data.qpos
            mujoco.mj_integratePos(model, shifted.qpos, data.qvel, h)
            mujoco.mj_kinematics(model, shifted)
            np.testing.assert_allclose((shifted.xpos[body] - data.xpos[body]) / h, twist.linear,
                                       rtol=1e-5, atol=1e-5)


def test_contact_geometry_agrees_with_the_contact_frames(setup):
    # MuJoCo's foot spheres' bottoms are the loader's contact frames (same URDF)
    robot, model, state_map = setup
    q, v = random_state(robot, np.random.default_rng(5))
    data = mujoco_data(model, state_map, q, v)
    pin_data = robot.new_data()
    pin.framesForwardKinematics(robot.model, pin_data, q)
    for leg, link in enumerate(robot.foot_links):
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link)
        foot = pin_data.oMf[robot.model.getFrameId(robot.foot_frames[leg])]
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body
                 and model.geom_contype[g]]
        bottoms = np.array([data.geom_xpos[g] - model.geom_size[g][0] * foot.rotation[:, 2]
                            for g in geoms])
        frames = np.array([pin_data.oMf[robot.model.getFrameId(f)].translation
                           for f in robot.contact_frames[leg]])
        np.testing.assert_allclose(np.sort(bottoms, axis=0), np.sort(frames, axis=0), atol=1e-12)


def test_timestep_must_divide_the_control_period():
    robot = load_robot("biped3d")
    assert build_mujoco_model(robot, 0.002)[1] == 2
    assert build_mujoco_model(robot, 0.001)[1] == 1
    with pytest.raises(ConfigError) as info:
        build_mujoco_model(robot, 0.0015)
    assert "mujoco.timestep" in str(info.value) and "0.0015" in str(info.value)


def test_point_mass_has_no_mujoco_plant():
    with pytest.raises(ConfigError, match="root_joint"):
        build_mujoco_model(load_robot("point_mass_biped"), 0.001)


# ================================================================= the plant
def standing_configuration(robot, clearance):
    q = robot.posture.copy()
    data = robot.new_data()
    pin.framesForwardKinematics(robot.model, data, q)
    lowest = min(data.oMf[robot.model.getFrameId(f)].translation[2]
                 for frames in robot.contact_frames for f in frames)
    q[2] += clearance - lowest
    return q


def com_velocity(robot, data, q, v):
    pin.centerOfMass(robot.model, data, q, v)
    return data.vcom[0].copy()


@pytest.mark.parametrize("name", ROBOTS)
def test_drop_contact_impulse_equals_momentum_change(name):
    robot = load_robot(name)
    plant = MujocoPlant(robot, 0.001, standing_configuration(robot, 0.1))
    data = robot.new_data()
    first = plant.measure()
    assert isinstance(first, Measurement) and not first.foot_contact.any()
    p0 = robot.mass * com_velocity(robot, data, first.q, first.v)
    impulse = np.zeros(3)
    touchdown = None
    ticks = 300
    meas = first
    for k in range(ticks):
        # a stiff joint PD on the posture (internal forces: they do not change the momentum);
        # with zero torques the legs fold and the ground impulse is small
        plant.step(400.0 * (robot.posture[7:] - meas.q[7:]) - 4.0 * meas.v[6:], np.zeros(3))
        meas = plant.measure()
        impulse += meas.foot_force.sum(axis=0) * plant.dt
        if touchdown is None and meas.foot_contact.any():
            touchdown = k
        # no force on a foot that does not touch
        assert np.all(meas.foot_force[~meas.foot_contact] == 0.0)
    assert plant.time == pytest.approx(ticks * 0.001)
    # free fall of 0.1 m takes sqrt(0.2 / g) = 143 ms
    assert touchdown is not None and abs(touchdown - 143) <= 5
    p1 = robot.mass * com_velocity(robot, data, meas.q, meas.v)
    momentum_change = p1 - p0 - robot.mass * np.array([0.0, 0.0, -G]) * ticks * plant.dt
    # the ground stopped the 1.4 m/s fall and carried the weight after it
    assert impulse[2] > robot.mass * (1.0 + G * (ticks - touchdown) * plant.dt)
    np.testing.assert_allclose(impulse, momentum_change, atol=0.01 * np.linalg.norm(impulse))


def test_foot_force_agrees_with_mujoco_external_body_forces():
    robot = load_robot("biped3d")
    plant = MujocoPlant(robot, 0.001, standing_configuration(robot, 0.0))
    for _ in range(300):  # stand with a stiff joint PD on the posture
        meas = plant.measure()
        tau = 2000.0 * (robot.posture[7:] - meas.q[7:]) - 50.0 * meas.v[6:]
        plant.step(tau, np.zeros(3))
    meas = plant.measure()
    assert meas.foot_contact.all()
    # independent: sum mj_contactForce (contact frame, normal from geom1 to geom2) per foot
    model, data = plant.model, plant.data
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link) for link in robot.foot_links]
    expected = np.zeros((2, 3))
    wrench = np.zeros(6)
    assert data.ncon == 2 * len(robot.contact_points[0])
    for i in range(data.ncon):
        contact = data.contact[i]
        assert floor in contact.geom
        foot_geom = contact.geom[1] if contact.geom[0] == floor else contact.geom[0]
        sign = 1.0 if contact.geom[0] == floor else -1.0  # the force on geom2 is +frame^T f
        mujoco.mj_contactForce(model, data, i, wrench)
        leg = bodies.index(model.geom_bodyid[foot_geom])
        expected[leg] += sign * contact.frame.reshape(3, 3).T @ wrench[:3]
    np.testing.assert_allclose(meas.foot_force, expected, atol=1e-9)
    # standing still: the feet carry the weight
    assert meas.foot_force[:, 2].sum() == pytest.approx(robot.mass * G, rel=0.02)
    assert meas.foot_force[0, 2] == pytest.approx(meas.foot_force[1, 2], rel=0.02)


def test_external_force_on_the_base_accelerates_the_com_by_f_over_m():
    robot = load_robot("biped3d_point")
    rng = np.random.default_rng(6)
    q0 = robot.posture.copy()
    q0[2] = 3.0
    v0 = 0.5 * rng.normal(size=robot.nv)
    f_ext = np.array([40.0, -25.0, 60.0])
    data = robot.new_data()
    accelerations = []
    for force in (np.zeros(3), f_ext):
        plant = MujocoPlant(robot, 0.002, q0, v0)
        assert plant.substeps == 2
        before = plant.measure()
        plant.step(np.zeros(robot.n_actuated), force)
        after = plant.measure()
        assert not after.foot_contact.any() and not after.foot_force.any()
        accelerations.append((com_velocity(robot, data, after.q, after.v)
                              - com_velocity(robot, data, before.q, before.v)) / plant.dt)
    np.testing.assert_allclose(accelerations[0], [0.0, 0.0, -G], atol=0.05)
    np.testing.assert_allclose(accelerations[1] - accelerations[0], f_ext / robot.mass,
                               rtol=1e-3, atol=1e-3)


def test_torques_are_clipped_and_reset_restores_the_state():
    robot = load_robot("biped3d")
    q0 = standing_configuration(robot, 0.5)
    plant = MujocoPlant(robot, 0.001, q0)
    plant.step(10.0 * robot.torque_limits, np.zeros(3))
    np.testing.assert_array_equal(plant.data.ctrl, robot.torque_limits)
    plant.step(-10.0 * robot.torque_limits, np.zeros(3))
    np.testing.assert_array_equal(plant.data.ctrl, -robot.torque_limits)
    meas = plant.measure()
    meas.q[:] = 0.0  # a copy: does not change the plant
    assert plant.measure().q[2] > 0.3
    v0 = np.zeros(robot.nv)
    v0[0] = 1.0
    plant.reset(q0, v0)
    assert plant.time == 0.0
    meas = plant.measure()
    np.testing.assert_allclose(meas.q, q0, atol=1e-15)
    np.testing.assert_allclose(meas.v, v0, atol=1e-15)
    with pytest.raises(ConfigError, match="q0"):
        plant.reset(q0[:-1])


def write_tetrahedron_stl(path):
    """A small binary STL (MuJoCo reads binary STL)."""
    v = [(0, 0, 0), (0.05, 0, 0), (0, 0.05, 0), (0, 0, 0.05)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    data = b"\0" * 80 + struct.pack("<I", len(faces))
    for face in faces:
        data += struct.pack("<3f", 0, 0, 0)
        for i in face:
            data += struct.pack("<3f", *v[i])
        data += b"\0\0"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)


def test_package_mesh_paths_are_resolved_and_visual_meshes_add_no_mass(tmp_path):
    folder = tmp_path / "biped3d"
    shutil.copytree(data_dir("robots") / "biped3d", folder)
    urdf = folder / "biped3d.urdf"
    urdf.write_text(urdf.read_text().replace(
        '<sphere radius="0.05"/>', '<mesh filename="package://biped3d/meshes/knee.stl"/>', 1))
    write_tetrahedron_stl(folder / "meshes" / "knee.stl")
    robot = load_robot(folder / "robot.toml")
    model, _ = build_mujoco_model(robot, 0.001)
    assert model.nmesh == 1
    assert model.body_mass.sum() == pytest.approx(robot.mass, rel=1e-12)
    shank = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "left_shank")
    assert model.body_mass[shank] == pytest.approx(1.5)


def test_a_diverging_simulation_ends_the_run_with_a_reason(tmp_path, monkeypatch):
    """MuJoCo resets its state after a non-finite acceleration (and writes MUJOCO_LOG.TXT into
    the working directory); the loop must end the run as fallen instead of going on."""
    from bid_wbc.run import RunOptions, simulate
    from bid_wbc.scenario import JoystickSchedule, Scenario
    from bid_wbc.sim import ForceWindow

    monkeypatch.chdir(tmp_path)
    scenario = Scenario(duration=0.2, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                        pushes=(ForceWindow((1e30, 0.0, 0.0), 0.05, 0.1),), name="blow")
    result = simulate("biped3d", scenario, RunOptions(robot="biped3d"))
    assert result.summary["status"] == "fell"
    assert "diverged" in result.summary["reason"] or "non-finite" in result.summary["reason"]
    assert result.summary["ticks"] <= 52
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
