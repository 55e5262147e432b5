"""Fault models in the loop (bid_wbc.sim.faults): measurement noise and bias, control delay, plant
mass error, their validation and the CLI.  Every expectation is computed here, independently of
the loop: statistics of the logged measurement error, the undelayed run's log shifted, the
apex integrated from the logged leg force with the plant's mass."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bid_wbc.cli import main
from bid_wbc.errors import ConfigError
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario, load_scenario
from bid_wbc.sim.faults import DelayLine, Faults

MASS, G, DT = 50.0, 9.81, 0.001  # controllers/paper.toml, the scenarios' default dt


def hop(duration: float, tracker: str = "projection", faults: Faults = Faults(), **scenario):
    """The paper's point mass hopping in place (joystick 0) for ``duration`` [s]."""
    sc = Scenario(duration=duration, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                  name="hop", **scenario)
    return simulate("paper", sc, RunOptions(tracker=tracker, faults=faults))


def first_stance(log) -> tuple[int, int, int]:
    """Rows of the first stance (first, last) and the first row of the second stance."""
    rows = np.flatnonzero(log["stance_leg"] >= 0)
    gaps = np.flatnonzero(np.diff(rows) > 1)
    assert len(gaps), "the run must reach a second stance"
    return int(rows[0]), int(rows[gaps[0]]), int(rows[gaps[0] + 1])


def scenario_file(tmp_path, faults_table: str, duration: float = 0.3):
    path = tmp_path / "faulty.toml"
    path.write_text(f"duration = {duration}\n\n[joystick]\nkeyframes = [[0.0, 0.0, 0.0, 0.0]]\n\n"
                    f"[faults]\n{faults_table}\n")
    return path


# ----------------------------------------------------------------------- noise and bias
NOISY = Faults(com_pos_noise=0.002, com_vel_noise=0.02, com_pos_bias=(0.01, -0.02, 0.005),
               com_vel_bias=(0.05, 0.0, -0.03), seed=3)


def test_measurement_error_has_the_set_mean_and_std():
    result = hop(2.0, faults=NOISY)
    log = result.log
    assert result.summary["status"] == "ok"
    n = len(log["t"])
    assert n == 2000
    for key, std, bias in (("com_pos", NOISY.com_pos_noise, NOISY.com_pos_bias),
                           ("com_vel", NOISY.com_vel_noise, NOISY.com_vel_bias)):
        error = log[f"{key}_meas"] - log[key]
        # 5 standard errors: mean std / sqrt(n), sample std about std / sqrt(2 (n - 1))
        np.testing.assert_array_less(np.abs(error.mean(axis=0) - bias), 5 * std / math.sqrt(n))
        np.testing.assert_array_less(np.abs(error.std(axis=0, ddof=1) - std),
                                     5 * std / math.sqrt(2 * (n - 1)))
        # white: neighbouring ticks uncorrelated (|r| within 5 / sqrt(n))
        centred = error - error.mean(axis=0)
        lag1 = (centred[1:] * centred[:-1]).mean(axis=0) / centred.var(axis=0)
        np.testing.assert_array_less(np.abs(lag1), 5 / math.sqrt(n))


def test_the_logged_state_is_the_plants_true_state():
    """com_pos, com_vel of a noisy run follow the exact integration of the logged forces with
    the plant's mass: the noise never enters the plant or the log's true state."""
    log = hop(1.0, faults=NOISY).log
    acc = (log["f_leg"] + log["f_ext"]) / MASS + np.array([0.0, 0.0, -G])
    pos, vel = log["com_pos"], log["com_vel"]
    np.testing.assert_allclose(pos[1:], pos[:-1] + vel[:-1] * DT + 0.5 * DT**2 * acc[:-1],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(vel[1:], vel[:-1] + acc[:-1] * DT, rtol=0, atol=1e-12)
    assert np.abs(log["com_pos_meas"] - pos).max() > 0.01  # the controller saw something else


def test_noise_is_reproducible_from_its_seed():
    first = hop(0.4, faults=NOISY).log
    again = hop(0.4, faults=NOISY).log
    other = hop(0.4, faults=Faults(**{**vars(NOISY), "seed": 4})).log
    assert set(first) == set(again)
    for key in first:
        np.testing.assert_array_equal(first[key], again[key], err_msg=key)
    assert not np.array_equal(first["com_pos_meas"], other["com_pos_meas"])
    assert not np.array_equal(first["com_vel_meas"], other["com_vel_meas"])
    # the documented draws: six standard normals a tick (position x, y, z, velocity x, y, z)
    normals = np.random.default_rng(NOISY.seed).standard_normal((len(first["t"]), 6))
    np.testing.assert_allclose(first["com_pos_meas"] - first["com_pos"],
                               NOISY.com_pos_bias + NOISY.com_pos_noise * normals[:, :3],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(first["com_vel_meas"] - first["com_vel"],
                               NOISY.com_vel_bias + NOISY.com_vel_noise * normals[:, 3:],
                               rtol=0, atol=1e-12)


def test_a_bias_alone_is_the_constant_offset():
    log = hop(0.4, faults=Faults(com_pos_bias=(0.0, 0.0, 0.01))).log
    np.testing.assert_allclose(log["com_pos_meas"] - log["com_pos"],
                               np.tile([0.0, 0.0, 0.01], (len(log["t"]), 1)), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(log["com_vel_meas"], log["com_vel"])


# ----------------------------------------------------------------------- delay
def test_delay_line_returns_the_command_d_ticks_old():
    line = DelayLine(3)
    assert [line.push(k) for k in range(8)] == [0, 0, 0, 0, 1, 2, 3, 4]
    identity = DelayLine(0)
    assert [identity.push(k) for k in range(4)] == [0, 1, 2, 3]
    bounded = DelayLine(3, horizon=8)  # the same commands, the last 3 never kept
    assert [bounded.push(k) for k in range(8)] == [0, 0, 0, 0, 1, 2, 3, 4]
    assert len(bounded._pending) == 0
    longer_than_the_run = DelayLine(10**9, horizon=5)
    assert [longer_than_the_run.push(k) for k in range(5)] == [0] * 5
    assert len(longer_than_the_run._pending) == 0


@pytest.mark.parametrize("ticks", [1, 3])
def test_delay_shifts_the_applied_leg_force(ticks):
    """The template's stance force is planned at touch-down (open loop): with the direct
    tracker the delayed run applies the undelayed run's first stance, d ticks later."""
    base = hop(0.6, "direct").log
    late = hop(0.6, "direct", Faults(delay_ticks=ticks)).log
    k0, k1, _ = first_stance(base)
    assert first_stance(late)[:2] == (k0, k1)  # the template sees the same flight
    assert not np.any(late["f_leg"][:k0 + ticks])
    np.testing.assert_array_equal(late["f_leg"][k0 + ticks:k1 + ticks + 1],
                                  base["f_leg"][k0:k1 + 1])
    assert np.abs(base["f_leg"][k0:k1 + 1, 2]).min() > 0  # a real force, not zeros
    # what the tracker computed is not delayed
    np.testing.assert_array_equal(late["f_contact"][k0:k1 + 1], base["f_contact"][k0:k1 + 1])


@pytest.mark.parametrize("tracker", ["projection", "qp"])
def test_delay_applies_the_first_stance_tick_late_with_feedback_trackers(tracker):
    """The projection and the QP react to the state: the runs agree until the first delayed
    force acts."""
    ticks = 2
    base = hop(0.3, tracker).log
    late = hop(0.3, tracker, Faults(delay_ticks=ticks)).log
    k0 = int(np.argmax(base["stance_leg"] >= 0))  # the first stance tick
    assert base["stance_leg"][k0] >= 0
    assert not np.any(late["f_leg"][:k0 + ticks])
    np.testing.assert_array_equal(late["f_leg"][k0 + ticks], base["f_leg"][k0])
    assert base["f_leg"][k0, 2] > 0
    np.testing.assert_array_equal(late["com_pos"][:k0 + 1], base["com_pos"][:k0 + 1])


# ----------------------------------------------------------------------- mass error
def integrate_stance(z0: float, vz0: float, forces: np.ndarray, mass: float) -> tuple[float, float]:
    """Height [m] and vertical velocity [m/s] after holding each force [N] for one tick."""
    z, vz = z0, vz0
    for force in forces:
        acc = force / mass - G
        z += vz * DT + 0.5 * acc * DT**2
        vz += acc * DT
    return z, vz


def logged_apex(log, after: int, before: int) -> float:
    return float(log["com_pos"][after:before, 2].max())


@pytest.mark.parametrize("error", [10.0, -10.0])
def test_mass_error_apex_is_the_integrated_one(error):
    plant_mass = MASS * (1 + error / 100)
    base = hop(0.9, "direct").log
    log = hop(0.9, "direct", Faults(mass_error=error)).log
    k0, k1, k2 = first_stance(log)
    assert first_stance(base)[:2] == (k0, k1)
    forces = log["f_leg"][k0:k1 + 1, 2]
    # the flight before is mass-free, and the template plans the same stance force
    np.testing.assert_array_equal(log["com_pos"][:k0 + 1], base["com_pos"][:k0 + 1])
    np.testing.assert_array_equal(forces, base["f_leg"][k0:k1 + 1, 2])
    z_to, vz_to = integrate_stance(log["com_pos"][k0, 2], log["com_vel"][k0, 2], forces,
                                   plant_mass)
    apex = z_to + vz_to**2 / (2 * G)
    sampling = G * DT**2 / 8  # the logged maximum is a tick's sample of the parabola
    assert 0 <= apex - logged_apex(log, k1 + 1, k2) <= sampling + 1e-12

    # impulse-momentum: take-off velocity v0 - g T + J / m and height z0 + v0 T - g T^2 / 2
    # + M / m, with J = sum F dt and M = sum F dt^2 (n - i - 1/2) over the n ticks
    n = len(forces)
    z0, v0 = base["com_pos"][k0, 2], base["com_vel"][k0, 2]
    impulse = forces.sum() * DT
    moment = (forces * (n - np.arange(n) - 0.5)).sum() * DT**2
    T = n * DT

    def apex_for(mass: float) -> float:
        v = v0 - G * T + impulse / mass
        return z0 + v0 * T - G * T**2 / 2 + moment / mass + v**2 / (2 * G)

    expected = apex_for(plant_mass) - apex_for(MASS)
    measured = logged_apex(log, k1 + 1, k2) - logged_apex(base, k1 + 1, first_stance(base)[2])
    assert abs(measured - expected) <= 2 * sampling + 1e-9
    assert abs(expected) > 0.05  # 10 % of mass moves the apex by centimetres
    assert (expected < 0) == (error > 0)  # a heavier plant hops lower


# ----------------------------------------------------------------------- no faults
@pytest.mark.parametrize("tracker", ["projection", "qp"])
def test_no_faults_is_the_unchanged_loop(tracker):
    plain = hop(0.6, tracker).log
    for faults in (Faults(), Faults(seed=9)):  # a seed alone is no fault
        log = hop(0.6, tracker, faults).log
        assert set(log) == set(plain)
        assert "com_pos_meas" not in log
        for key in plain:
            np.testing.assert_array_equal(log[key], plain[key], err_msg=key)


def test_the_fault_path_with_zero_effects_changes_nothing():
    """An active fault that changes nothing here (floor_step without a floor_height) runs the
    fault path: zero offsets, no delay, the nominal mass give the same log."""
    plain = hop(0.6).log
    log = hop(0.6, faults=Faults(floor_step=1)).log
    assert set(log) == set(plain) | {"com_pos_meas", "com_vel_meas"}
    for key in plain:
        np.testing.assert_array_equal(log[key], plain[key], err_msg=key)
    np.testing.assert_array_equal(log["com_pos_meas"], log["com_pos"])


# ----------------------------------------------------------------------- scenarios, options
def test_scenario_faults_are_applied_and_options_override_them(tmp_path):
    path = scenario_file(tmp_path, "com_pos_noise = 0.002\ndelay_ticks = 2\nseed = 5")
    scenario = load_scenario(path)
    assert scenario.faults == Faults(com_pos_noise=0.002, delay_ticks=2, seed=5)
    result = simulate("paper", scenario, RunOptions(tracker="projection",
                                                    faults=Faults(mass_error=5.0, seed=6)))
    assert result.summary["faults"]["com_pos_noise"] == 0.002
    assert result.summary["faults"]["delay_ticks"] == 2
    assert result.summary["faults"]["mass_error"] == 5.0
    assert result.summary["faults"]["seed"] == 6
    error = result.log["com_pos_meas"] - result.log["com_pos"]
    normals = np.random.default_rng(6).standard_normal((len(error), 6))
    np.testing.assert_allclose(error, 0.002 * normals[:, :3], rtol=0, atol=1e-12)


def test_cli_faults_override_the_scenario(tmp_path, capsys):
    path = scenario_file(tmp_path, "com_pos_noise = 0.002\ndelay_ticks = 2\nseed = 5")
    out = tmp_path / "out"
    argv = ["run", "--scenario", str(path), "--no-qp", "--com-pos-noise", "0",
            "--com-vel-bias", "0.1,0,-0.05", "--mass-error", "-5", "--json", "--out", str(out)]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["faults"] == {"com_pos_noise": 0.0, "com_vel_noise": 0.0,
                                 "com_pos_bias": [0.0, 0.0, 0.0],
                                 "com_vel_bias": [0.1, 0.0, -0.05], "delay_ticks": 2,
                                 "mass_error": -5.0, "floor_height": 0.0, "floor_step": 0,
                                 "seed": 5}
    assert summary["overrides"]["faults"] == {"com_pos_noise": 0.0,
                                              "com_vel_bias": "0.1,0,-0.05", "mass_error": -5.0}
    with np.load(out / "log.npz") as data:
        np.testing.assert_allclose(data["com_vel_meas"] - data["com_vel"],
                                   np.tile([0.1, 0.0, -0.05], (len(data["t"]), 1)),
                                   rtol=0, atol=1e-12)
        np.testing.assert_array_equal(data["com_pos_meas"], data["com_pos"])


# ----------------------------------------------------------------------- validation
@pytest.mark.parametrize("kwargs,field", [
    ({"com_pos_noise": -0.1}, "faults.com_pos_noise"),
    ({"com_vel_noise": math.nan}, "faults.com_vel_noise"),
    ({"com_pos_bias": (1.0, 2.0)}, "faults.com_pos_bias"),
    ({"com_vel_bias": (0.0, 0.0, math.inf)}, "faults.com_vel_bias"),
    ({"delay_ticks": 1.5}, "faults.delay_ticks"),
    ({"delay_ticks": -1}, "faults.delay_ticks"),
    ({"mass_error": 95.0}, "faults.mass_error"),
    ({"mass_error": True}, "faults.mass_error"),
    ({"seed": -1}, "faults.seed"),
    ({"floor_step": "x"}, "faults.floor_step"),
])
def test_bad_fault_values_name_the_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        Faults(**kwargs)
    assert info.value.field == field


@pytest.mark.parametrize("table,field", [
    ("com_pos_noise = -0.1", "faults.com_pos_noise"),
    ("com_vel_noise = nan", "faults.com_vel_noise"),
    ("com_pos_bias = [1.0, 2.0]", "faults.com_pos_bias"),
    ("com_vel_bias = [0.0, 0.0, inf]", "faults.com_vel_bias"),
    ('com_vel_bias = "fast"', "faults.com_vel_bias"),
    ("delay_ticks = 1.5", "faults.delay_ticks"),
    ("delay_ticks = -1", "faults.delay_ticks"),
    ("mass_error = 95.0", "faults.mass_error"),
    ("mass_error = true", "faults.mass_error"),
    ("seed = -1", "faults.seed"),
    ('floor_step = "x"', "faults.floor_step"),
    ("com_pos_nois = 0.1", "faults.com_pos_nois"),
])
def test_bad_scenario_faults_name_the_field_and_file(tmp_path, table, field, capsys):
    path = scenario_file(tmp_path, table)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == field and info.value.source == str(path)
    assert main(["run", "--scenario", str(path), "--no-qp"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0] and str(path) in err[0]


def test_a_faults_key_that_is_not_a_table(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("duration = 1.0\nfaults = 3\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.field == "faults"


def test_the_floor_change_needs_a_plant_with_a_moving_floor(tmp_path, capsys):
    """The floor change is a fault of the point-mass plant and of MuJoCo: a scenario's, the
    options' and the CLI's floor change run there (the feet land on the changed floor,
    tests/test_terrain.py, tests/test_multibody_floor_change.py); in Drake or with the Raibert
    baseline it is one line naming the field."""
    path = scenario_file(tmp_path, "floor_height = 0.05\nfloor_step = 2")
    result = simulate("paper", load_scenario(path).with_overrides(duration=1.5),
                      RunOptions(tracker="projection"))
    stance = result.log["stance_leg"] >= 0
    first = np.flatnonzero(stance[1:] & ~stance[:-1]) + 1
    feet = [result.log["foot_pos"][k, result.log["stance_leg"][k], 2] for k in first]
    assert feet[0] == 0.0 and np.allclose(feet[1:], 0.05) and len(feet) >= 2
    with pytest.raises(ConfigError) as info:
        simulate("biped3d", load_scenario(path), RunOptions(robot="biped3d", engine="drake"))
    assert info.value.field == "faults.floor_height" and "Drake" in str(info.value)
    with pytest.raises(ConfigError) as info:
        simulate("raibert", load_scenario(path), RunOptions(tracker="projection"))
    assert info.value.field == "faults.floor_height" and "Raibert" in str(info.value)
    out = tmp_path / "out"
    argv = ["run", "--controller", "raibert", "--no-qp", "--floor-height", "0.05",
            "--floor-step", "2", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "faults.floor_height" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("argv,option", [
    (["--com-pos-noise", "-1"], "--com-pos-noise"),
    (["--com-vel-noise", "nan"], "--com-vel-noise"),
    (["--com-vel-noise", "fast"], "--com-vel-noise"),
    (["--com-pos-bias", "1,2"], "--com-pos-bias"),
    (["--com-vel-bias", "0,0,inf"], "--com-vel-bias"),
    (["--delay-ticks", "1.5"], "--delay-ticks"),
    (["--delay-ticks", "-2"], "--delay-ticks"),
    (["--mass-error", "95"], "--mass-error"),
    (["--mass-error", "-95"], "--mass-error"),
    (["--seed", "-1"], "--seed"),
])
def test_cli_bad_fault_options_exit_2_with_one_line(argv, option, capsys):
    assert main(["run", "--no-qp", "--duration", "0.1"] + argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and option in err[0] and err[0].startswith("bid-wbc: error: ")
    assert captured.out == ""


# ----------------------------------------------------------------------- multibody
def test_multibody_plant_mass_and_measurement_error():
    """biped3d in MuJoCo: the plant's bodies carry the mass error; the controller sees the base
    (so the CoM) moved by the offsets; the log keeps the true CoM of the logged q, v."""
    import pinocchio as pin

    from bid_wbc.config import load_controller
    from bid_wbc.robot import load_robot
    from bid_wbc.assembly import build_run
    from bid_wbc.sim import MujocoPlant
    from bid_wbc.template import Joystick

    robot = load_robot("biped3d")
    nominal = MujocoPlant(robot, DT, robot.configuration_from_com(np.array([0.0, 0.0, 1.1])))
    assert nominal.model.body_mass.sum() == pytest.approx(robot.mass, rel=1e-9)
    faults = Faults(com_pos_noise=0.001, com_vel_noise=0.01, com_pos_bias=(0.0, 0.01, 0.0),
                    com_vel_bias=(0.02, 0.0, 0.0), delay_ticks=2, mass_error=8.0, seed=2)
    scenario = Scenario(duration=0.06, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0))
    com = np.array([0.0, 0.0, 1.1])
    parts = build_run(load_controller("biped3d"), scenario, RunOptions(robot="biped3d"),
                      Joystick(pos=com[:2]), com, faults)
    model = parts.plant.model
    np.testing.assert_allclose(model.body_mass, 1.08 * nominal.model.body_mass, rtol=1e-12)
    np.testing.assert_allclose(model.body_inertia, 1.08 * nominal.model.body_inertia, rtol=1e-12)
    assert model.body_subtreemass[0] == pytest.approx(1.08 * robot.mass, rel=1e-9)

    options = RunOptions(robot="biped3d", faults=faults)
    result = simulate("biped3d", scenario, options)
    log = result.log
    assert result.summary["status"] == "ok" and len(log["t"]) == 60
    data = robot.model.createData()
    for k in range(len(log["t"])):
        pin.centerOfMass(robot.model, data, log["q"][k], log["v"][k])
        np.testing.assert_allclose(log["com_pos"][k], data.com[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(log["com_vel"][k], data.vcom[0], rtol=0, atol=1e-12)
    normals = np.random.default_rng(2).standard_normal((60, 6))
    np.testing.assert_allclose(log["com_pos_meas"] - log["com_pos"],
                               faults.com_pos_bias + 0.001 * normals[:, :3], rtol=0, atol=1e-9)
    np.testing.assert_allclose(log["com_vel_meas"] - log["com_vel"],
                               faults.com_vel_bias + 0.01 * normals[:, 3:], rtol=0, atol=1e-9)
    # the delay: the first command is applied for ticks 0 .. d
    undelayed = simulate("biped3d", scenario, RunOptions(
        robot="biped3d", faults=Faults(**{**vars(faults), "delay_ticks": 0}))).log
    for k in range(3):
        np.testing.assert_array_equal(log["tau"][k], undelayed["tau"][0])
    assert not np.array_equal(undelayed["tau"][1], undelayed["tau"][0])


def test_random_fault_options_keep_the_cli_contract(tmp_path, capsys):
    """Seeded random fault options, valid and not, extreme levels included: exit 0 or 1 with a
    strict-JSON summary, or 2 with one line; never a traceback."""
    rng = np.random.default_rng(20261216)
    values = {
        "--com-pos-noise": ["0", "0.001", "0.05", "1e308", "-0.1", "nan", "x"],
        "--com-vel-noise": ["0", "0.01", "1e5", "1e308", "-1", "inf"],
        "--com-pos-bias": ["0,0,0", "0.01,-0.01,0.02", "0,0,-5", "0,0,1e308", "1,2", "a,b,c"],
        "--com-vel-bias": ["0.1,0,0", "-1e300,0,0", "0,0,nan", "1,2,3,4"],
        "--delay-ticks": ["0", "1", "5", "1000000000", "-1", "2.5"],
        "--mass-error": ["0", "-90", "90", "12.5", "90.1", "-1e9"],
        "--seed": ["0", "7", "4294967296", "-3", "z"],
    }
    for case in range(25):
        argv = ["run", "--duration", "0.05", "--json", "--no-qp" if case % 3 else "--no-projection"]
        for option, choices in values.items():
            if rng.random() < 0.5:
                argv += [option, str(rng.choice(choices))]
        status = main(argv)
        captured = capsys.readouterr()
        assert status in (0, 1, 2), argv
        if status == 2:
            assert len(captured.err.strip().splitlines()) == 1, (argv, captured.err)
            assert captured.out == ""
        else:
            summary = json.loads(captured.out)
            assert summary["status"] == ("ok" if status == 0 else "fell"), argv
