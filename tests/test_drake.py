"""The Drake engine (``bid-wbc run --engine drake``, the ``drake`` extra): the plant built from
the same URDF and robot.toml as Pinocchio, its sensors, the controller as a Drake LeafSystem,
and the acceptance runs (hopping, running at 1 and 2 m/s, the G1, the example), each in a fresh
process, two at a time.  Every number comes from the log's raw fields (tests/mb_measure.py).

The running thresholds are those of tests/test_multibody_running.py for MuJoCo; they all hold in
Drake at 1 and 2 m/s (docs/engines.md lists both engines' numbers).
"""
from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from bid_wbc.errors import ConfigError
from bid_wbc.robot import load_robot
from bid_wbc.run import RunOptions
from bid_wbc.sim.drake_model import drake_available
from bid_wbc.sim.plant import Measurement

import mb_measure as mb

ROOT = Path(__file__).resolve().parents[1]
needs_drake = pytest.mark.skipif(not drake_available(), reason="the drake extra is not installed")
G = 9.81
DESIGN_APEX = 1.1
HOP = ["--robot", "biped3d", "--engine", "drake", "--controller", "biped3d_hop", "--speed", "0,0",
       "--duration", "6"]


def run_speed(v: float) -> list[str]:
    return ["--robot", "biped3d", "--engine", "drake", "--speed", f"{v:g},0", "--duration", "20"]


# ================================================================= the option, without Drake
def test_engine_is_validated():
    with pytest.raises(ConfigError, match="engine"):
        RunOptions(engine="bullet")
    assert RunOptions().engine == "mujoco"


def test_drake_runs_multibody_robots_only():
    from bid_wbc.run import simulate
    from bid_wbc.scenario import Scenario

    with pytest.raises(ConfigError) as info:
        simulate("paper", Scenario(duration=0.1), RunOptions(engine="drake"))
    assert info.value.field == "engine" and "rigid_foot" in str(info.value)


def test_a_missing_drake_is_one_line_naming_the_extra(monkeypatch, capsys, tmp_path):
    import bid_wbc.sim.drake_model as drake_model
    from bid_wbc.cli import main

    monkeypatch.setattr(drake_model, "drake_available", lambda: False)
    out = tmp_path / "out"
    assert main(["run", *HOP[:-1], "0.1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["bid-wbc: error: engine = 'drake': needs the drake extra: "
                   "pip install -e '.[drake]' (or pip install drake)"]
    assert not out.exists()


def test_the_drake_table_is_checked_and_defaults_to_mujocos_friction(tmp_path):
    import shutil

    robot = load_robot("biped3d")
    assert robot.drake.friction == robot.mujoco.friction == 0.8
    assert robot.drake.approximation == "lagged" and robot.drake.timestep == 0.001
    folder = tmp_path / "biped3d"
    shutil.copytree(ROOT / "robots" / "biped3d", folder)
    toml = folder / "robot.toml"
    text = toml.read_text().split("\n[drake]")[0]  # biped3d's table states the defaults
    toml.write_text(text)
    assert load_robot(toml).drake == robot.drake
    toml.write_text(text + "\n[drake]\nfriction = 0.6\napproximation = \"sap\"\n")
    assert load_robot(toml).drake.friction == 0.6
    toml.write_text(text + "\n[drake]\napproximation = \"tamsi\"\n")
    with pytest.raises(ConfigError, match="drake.approximation"):
        load_robot(toml)
    toml.write_text(text + "\n[drake]\nstiffness = 1.0\n")
    with pytest.raises(ConfigError, match="drake.stiffness"):
        load_robot(toml)


# ================================================================= the model
def random_state(robot, rng, height=1.5):
    lower = robot.model.lowerPositionLimit.copy()
    upper = robot.model.upperPositionLimit.copy()
    lower[:3], upper[:3] = [-1.0, -1.0, height], [1.0, 1.0, height + 0.5]
    return pin.randomConfiguration(robot.model, lower, upper), rng.normal(size=robot.nv)


def drake_robot(name: str, visual: bool = False):
    from pydrake.systems.framework import DiagramBuilder

    from bid_wbc.sim.drake_model import add_robot

    robot = load_robot(name)
    builder = DiagramBuilder()
    handles = add_robot(builder, robot, visual=visual)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return robot, handles, diagram, handles.plant.GetMyMutableContextFromRoot(context)


@needs_drake
@pytest.mark.parametrize("name", ["biped3d", "biped3d_point", "g1"])
def test_the_drake_model_is_pinocchios(name):
    """Masses, CoM, kinetic energy and the state maps agree at random states; joints are
    matched by name; one actuator per actuated joint with the robot's limit; one sphere per
    contact point, its bottom at the contact frame."""
    robot, handles, _, context = drake_robot(name)
    plant, state_map = handles.plant, handles.state_map
    assert plant.time_step() == robot.drake.timestep > 0
    assert plant.num_positions() == robot.nq and plant.num_velocities() == robot.nv
    assert plant.CalcTotalMass(context) == pytest.approx(robot.mass, rel=1e-12)
    u = state_map.to_actuation(np.arange(robot.n_actuated, dtype=float))
    for k, index in enumerate(plant.GetJointActuatorIndices()):
        actuator = plant.get_joint_actuator(index)
        j = robot.actuated_joints.index(actuator.joint().name())
        assert u[k] == j and actuator.effort_limit() == robot.torque_limits[j]
    rng = np.random.default_rng(3)
    data = robot.new_data()
    for _ in range(4):
        q, v = random_state(robot, rng)
        x = state_map.to_drake(q, v)
        q2, v2 = state_map.to_pinocchio(x)
        np.testing.assert_allclose(q2, q, atol=1e-14)
        np.testing.assert_allclose(v2, v, atol=1e-12)
        plant.SetPositionsAndVelocities(context, x)
        np.testing.assert_allclose(plant.CalcCenterOfMassPositionInWorld(context),
                                   pin.centerOfMass(robot.model, data, q), atol=1e-12)
        assert plant.CalcKineticEnergy(context) == pytest.approx(
            pin.computeKineticEnergy(robot.model, data, q, v), rel=1e-10)
        np.testing.assert_allclose(
            plant.CalcCenterOfMassTranslationalVelocityInWorld(context),
            com_velocity(robot, data, q, v), atol=1e-10)
        # sphere bottoms (in the foot frame's -z) are the contact frames
        inspector = handles.scene_graph.model_inspector()
        pin.framesForwardKinematics(robot.model, data, q)
        for leg, body in enumerate(handles.foot_bodies):
            ids = plant.GetCollisionGeometriesForBody(body)
            assert len(ids) == len(robot.contact_points[leg])
            foot = data.oMf[robot.frame_id(robot.foot_frames[leg])]
            pose = plant.EvalBodyPoseInWorld(context, body)
            bottoms = np.array([pose.multiply(inspector.GetPoseInFrame(g)).translation()
                                - robot.drake.contact_radius * foot.rotation[:, 2] for g in ids])
            frames = np.array([data.oMf[robot.frame_id(f)].translation
                               for f in robot.contact_frames[leg]])
            np.testing.assert_allclose(np.sort(bottoms, axis=0), np.sort(frames, axis=0),
                                       atol=1e-12)


@needs_drake
def test_the_terrains_solids_are_the_mujoco_plants():
    from pydrake.systems.framework import DiagramBuilder

    from bid_wbc.scenario import load_scenario
    from bid_wbc.sim.drake_model import add_robot, terrain_solids
    from bid_wbc.sim.mujoco_model import build_mujoco_model

    terrain = load_scenario("stairs_up_down").terrain
    robot = load_robot("biped3d")
    handles = add_robot(DiagramBuilder(), robot, terrain)
    world = handles.plant.GetCollisionGeometriesForBody(handles.plant.world_body())
    solids = terrain_solids(terrain)
    assert len(world) == 1 + len(solids) >= 3  # the ground and the steps
    model, _ = build_mujoco_model(robot, 0.001, terrain)
    assert sum(model.geom(g).name.startswith("terrain_") for g in range(model.ngeom)) \
        == len(solids)


@needs_drake
def test_the_example_robots_visual_geometry_loads():
    _, handles, _, _ = drake_robot("biped3d", visual=True)
    inspector = handles.scene_graph.model_inspector()
    assert inspector.num_geometries() > 9  # visuals on top of the 8 spheres and the ground


# ================================================================= the plant
def standing(robot, clearance):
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


@needs_drake
@pytest.mark.parametrize("name", ["biped3d", "biped3d_point"])
def test_drop_contact_impulse_equals_momentum_change(name):
    from bid_wbc.sim.drake_plant import DrakePlant

    robot = load_robot(name)
    plant = DrakePlant(robot, 0.001, standing(robot, 0.1))
    data = robot.new_data()
    meas = first = plant.measure()
    assert isinstance(first, Measurement) and not first.foot_contact.any()
    p0 = robot.mass * com_velocity(robot, data, first.q, first.v)
    impulse, touchdown, ticks = np.zeros(3), None, 300
    for k in range(ticks):
        plant.step(400.0 * (robot.posture[7:] - meas.q[7:]) - 4.0 * meas.v[6:], np.zeros(3))
        meas = plant.measure()
        impulse += meas.foot_force.sum(axis=0) * plant.dt
        if touchdown is None and meas.foot_contact.any():
            touchdown = k
        assert np.all(meas.foot_force[~meas.foot_contact] == 0.0)
    assert plant.time == pytest.approx(ticks * 0.001)
    assert touchdown is not None and abs(touchdown - 143) <= 5  # free fall of 0.1 m
    p1 = robot.mass * com_velocity(robot, data, meas.q, meas.v)
    momentum_change = p1 - p0 - robot.mass * np.array([0.0, 0.0, -G]) * ticks * plant.dt
    assert impulse[2] > robot.mass * (1.0 + G * (ticks - touchdown) * plant.dt)
    np.testing.assert_allclose(impulse, momentum_change, atol=0.01 * np.linalg.norm(impulse))


@needs_drake
def test_external_force_and_mass_scale_and_torque_clipping():
    from bid_wbc.sim.drake_plant import DrakePlant

    robot = load_robot("biped3d_point")
    rng = np.random.default_rng(6)
    q0 = robot.posture.copy()
    q0[2] = 3.0
    v0 = 0.5 * rng.normal(size=robot.nv)
    f_ext = np.array([40.0, -25.0, 60.0])
    data = robot.new_data()
    accelerations = []
    for force in (np.zeros(3), f_ext):
        plant = DrakePlant(robot, 0.002, q0, v0)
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
    # a 10 % heavier plant: mass and rotational inertia scaled, the push accelerates it less
    heavy = DrakePlant(robot, 0.002, q0, v0, mass_scale=1.1)
    assert heavy.plant.CalcTotalMass(heavy.plant_context) == pytest.approx(1.1 * robot.mass)
    assert heavy.plant.CalcKineticEnergy(heavy.plant_context) == pytest.approx(
        1.1 * pin.computeKineticEnergy(robot.model, data, q0, v0), rel=1e-10)
    # torques beyond the limits are clipped; the command as given is the applied_command
    plant = DrakePlant(robot, 0.001, q0)
    command = 10.0 * robot.torque_limits
    plant.step(command, np.zeros(3))
    u = plant.plant.get_actuation_input_port().Eval(plant.plant_context)
    np.testing.assert_array_equal(plant.state_map.from_actuation(u), robot.torque_limits)
    assert plant.applied_command is command
    plant.reset(q0, v0)
    assert plant.time == 0.0
    np.testing.assert_allclose(plant.measure().v, v0, atol=1e-14)


@needs_drake
def test_the_plants_timestep_must_divide_the_control_period():
    from bid_wbc.sim.drake_plant import DrakePlant

    robot = load_robot("biped3d")
    with pytest.raises(ConfigError, match="drake.timestep"):
        DrakePlant(robot, 0.0015, robot.posture)


# ================================================================= the LeafSystem
@needs_drake
def test_the_controller_system_computes_tick_zero_at_initialization():
    """Its torques output after Simulator.Initialize is tick 0 of a fresh controller on the
    same measurement; without contact input it says what to connect."""
    from pydrake.systems.analysis import Simulator

    from bid_wbc.drake import BidWbcController
    from bid_wbc.scenario import JoystickSchedule, Scenario

    _, handles, _, _ = drake_robot("biped3d")
    scenario = Scenario(duration=1.0, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0))
    options = RunOptions(robot="biped3d")
    system = BidWbcController(handles.plant, "biped3d_hop", scenario, options)
    reference = BidWbcController(handles.plant, "biped3d_hop", scenario, options)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    system.GetInputPort("state").FixValue(context, system.initial_state())
    with pytest.raises(ConfigError, match="contact_results"):
        simulator.Initialize()
    system.close()
    system = BidWbcController(handles.plant, "biped3d_hop", scenario, options)
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    system.GetInputPort("state").FixValue(context, system.initial_state())
    system.GetInputPort("foot_contact").FixValue(context, [0.0, 0.0])
    system.GetInputPort("joystick").FixValue(context, [0.0, 0.0, 0.0])
    simulator.Initialize()
    torques = system.state_map.from_actuation(system.get_output_port(0).Eval(context))
    q0, v0 = reference.state_map.to_pinocchio(reference.initial_state())
    expected = reference.torques(0, Measurement(q0, v0, np.zeros(2, bool), np.zeros((2, 3))),
                                 (0.0, 0.0, 0.0))
    assert torques.tobytes() == expected.tobytes() and np.abs(expected).max() > 1.0
    assert system.tick_of(0.0005) == 1 and system.tick_of(0.0) == 0
    for controller in (system, reference):
        controller.close()


@needs_drake
def test_view_and_html_work_as_with_mujoco(tmp_path, capsys, monkeypatch):
    """``--view`` streams the Drake run's rows (the robot drawn from q) and ``--html`` writes
    the page, as with MuJoCo: both read the log, which has the same fields."""
    import meshcat

    import bid_wbc.viz
    from bid_wbc.cli import main
    from bid_wbc.viz import RecordingWindow

    ticks = []

    class FakeLiveView:
        def __init__(self, vis, mass, dt, wait=False, robot=None, **kwargs):
            assert robot == "biped3d" and mass == pytest.approx(50.0)

        def on_tick(self, row):
            assert row["q"].shape == (19,) and row["foot_force"].shape == (2, 3)
            ticks.append(row["t"])

    monkeypatch.setattr(bid_wbc.viz, "start_server",
                        lambda *a, **k: (meshcat.Visualizer(window=RecordingWindow()), "http://x"))
    monkeypatch.setattr(bid_wbc.viz, "LiveView", FakeLiveView)
    html, out = tmp_path / "hop.html", tmp_path / "out"
    assert main(["run", *HOP[:-1], "0.3", "--view", "--html", str(html), "--out", str(out),
                 "--quiet"]) == 0
    assert len(ticks) == 300 and html.stat().st_size > 100_000
    with np.load(out / "log.npz") as drake_log:
        fields = set(drake_log.files)
    assert main(["run", *[a if a != "drake" else "mujoco" for a in HOP[:-1]], "0.3",
                 "--out", str(tmp_path / "mujoco"), "--quiet"]) == 0
    with np.load(tmp_path / "mujoco" / "log.npz") as mujoco_log:
        assert fields == set(mujoco_log.files) | {"com_plan"}
    assert main(["view", str(out / "log.npz"), "--html", str(tmp_path / "replay.html")]) == 0


# ================================================================= acceptance runs
def _bid_wbc(args, out, seed):
    env = dict(os.environ, PYTHONHASHSEED=str(seed))
    return subprocess.run([sys.executable, "-c", "import sys; from bid_wbc.cli import main; "
                           "sys.exit(main())", "run", *args, "--out", str(out), "--quiet"],
                          env=env, capture_output=True, text=True, timeout=900)


def _load(path):
    with np.load(path) as log:
        return {key: log[key] for key in log.files}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each acceptance command in a fresh process, two at a time (the machine's cores), the
    longest first."""
    if not drake_available():
        pytest.skip("the drake extra is not installed")
    root = tmp_path_factory.mktemp("drake")
    example = root / "example.npz"
    jobs = {
        "run1": lambda: _bid_wbc(run_speed(1.0), root / "run1", 1),
        "run2": lambda: _bid_wbc(run_speed(2.0), root / "run2", 1),
        "g1": lambda: _bid_wbc(["--robot", "g1", "--controller", "g1_hop", "--engine", "drake",
                                "--speed", "0,0", "--duration", "6"], root / "g1", 1),
        "hop_a": lambda: _bid_wbc(HOP, root / "hop_a", 1),
        "hop_b": lambda: _bid_wbc(HOP, root / "hop_b", 7),
        "example": lambda: subprocess.run(
            [sys.executable, str(ROOT / "examples" / "drake_biped3d.py"), "--no-meshcat",
             "--save", str(example)], capture_output=True, text=True, timeout=900),
    }
    with ThreadPoolExecutor(2) as pool:
        done = dict(zip(jobs, pool.map(lambda job: job(), jobs.values())))
    out = {"procs": done}
    for name in jobs:
        path = example if name == "example" else root / name / "log.npz"
        out[name] = _load(path) if path.is_file() else None
    return out


def _ok(runs, name):
    proc = runs["procs"][name]
    assert proc.returncode == 0, f"{name}: {proc.stdout[-2000:]} {proc.stderr[-2000:]}"
    return runs[name]


@needs_drake
def test_two_foot_hopping_in_place_meets_the_template(runs):
    log = _ok(runs, "hop_a")
    heights = mb.apexes(log)
    assert len(heights) >= 12, heights
    assert np.all(np.abs(heights[2:] - DESIGN_APEX) < 0.01), heights  # from the 3rd hop
    assert max(mb.slips(log)) < 0.002
    assert mb.tilt_deg(log).max() < 5.0
    assert np.abs(log["com_pos"][:, :2]).max() < 0.10
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d")


@needs_drake
def test_two_drake_runs_in_fresh_processes_are_bit_identical(runs):
    a, b = _ok(runs, "hop_a"), _ok(runs, "hop_b")
    assert set(a) == set(b)
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].tobytes() == b[key].tobytes(), key


@needs_drake
@pytest.mark.parametrize("speed, td_mean", [(1.0, 0.03), (2.0, 0.05)])
def test_steady_running_from_standing(runs, speed, td_mean):
    """tests/test_multibody_running.py's thresholds for MuJoCo, every one."""
    log = _ok(runs, f"run{speed:g}")
    steps = mb.stances(log)
    assert len(steps) >= 40
    legs = [int(log["stance_leg"][a]) for a, _ in steps]
    assert all(x != y for x, y in zip(legs, legs[1:])), "legs must alternate"
    assert abs(mb.mean_speed_last(log, 10.0) - speed) <= 0.1 * speed
    times, com_error, foot_error = mb.touchdown_errors(log)
    late = times >= 3.0
    assert com_error[late].mean() < td_mean and com_error[late].max() < 0.10
    assert foot_error[late].max() < 0.02
    assert max(mb.slips(log, skip=2)) < 0.015
    after = log["t"] >= 3.0
    assert mb.tilt_deg(log)[after].max() < 10.0
    assert mb.stride_heading_errors(log, after=3.0).max() < 0.05
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d")
    assert np.median(mb.force_tracking(log)) < 0.10  # Drake's ground force is the template's


@needs_drake
def test_the_g1_hops_in_place_for_six_seconds(runs):
    log = _ok(runs, "g1")
    assert len(log["t"]) == 6000 and len(mb.stances(log)) >= 20
    assert np.all(log["qp_status"] != 2), "a QP fell back"
    limits = load_robot("g1").torque_limits  # the URDF's effort limits (example-robot-data)
    assert np.all(np.abs(log["tau"]) <= limits * (1 + 1e-9))
    heights = mb.apexes(log)
    assert np.all(np.abs(heights[2:] - 0.70) < 0.02), heights  # controllers/g1_hop.toml: 0.70 m


@needs_drake
def test_the_example_diagram_hops_to_its_end_with_the_runs_torques(runs):
    """examples/drake_biped3d.py (its own diagram, the LeafSystem controller) hops 6 s without
    a fall; at every tick its controller saw the state the --engine drake run's controller saw
    and gave the same torques, bit for bit."""
    ticks = _ok(runs, "example")
    out = runs["procs"]["example"].stdout
    assert out.startswith("ok: biped3d_hop on biped3d in a Drake diagram, 6000 ticks"), out
    log = _ok(runs, "hop_a")
    assert ticks["tau"].shape == log["tau"].shape
    assert ticks["q"].tobytes() == log["q"].tobytes()
    assert ticks["tau"].tobytes() == log["tau"].tobytes()
