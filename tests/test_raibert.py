"""The Raibert baseline (controllers/raibert.toml) on the paper's point mass, in the same loop as BID.

Every check recomputes what it needs from the logged states (apexes from the ballistic flight,
the foot-placement law from the logged CoM velocity and joystick, the spring-mass stance time by
numerical integration), not from the controller's own code.
"""
from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest

from bid_wbc.cli import main
from bid_wbc.config import load_controller
from bid_wbc.errors import ConfigError
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario

ROOT = Path(__file__).resolve().parents[1]
RAIBERT = ROOT / "controllers" / "raibert.toml"
G = 9.81
MASS = 50.0
APEX = 1.1          # controllers/raibert.toml: z_floor + apex_height [m]
R0 = 1.0            # raibert.leg_length [m]
SWAY = 0.06         # template.sway_offset [m]
DT = 0.001


@functools.lru_cache(maxsize=None)
def run(scenario: str | tuple = "default", tracker: str = "projection", record_plan: bool = False):
    """A cached run: the shipped scenario ``scenario``, or (vx, yaw_rate, duration) constant."""
    if isinstance(scenario, tuple):
        vx, yaw_rate, duration = scenario
        scenario = Scenario(duration=duration, joystick=JoystickSchedule.constant(vx, 0.0, yaw_rate),
                            pushes=(), name="constant")
    return simulate("raibert", scenario, RunOptions(tracker=tracker, record_plan=record_plan))


def intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of the runs of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(int), [0]))))
    return list(zip(edges[::2], edges[1::2]))


def stances(log) -> list[tuple[int, int]]:
    return intervals(log["stance_leg"] >= 0)


def flight_apex_heights(log, t_min: float) -> list[float]:
    """Apex of each complete flight after ``t_min``: the highest point of the ballistic arc
    through the logged states, found within the tick where z_dot changes sign."""
    z, vz, t = log["com_pos"][:, 2], log["com_vel"][:, 2], log["t"]
    apexes = []
    for start, stop in intervals(log["stance_leg"] < 0):
        if start == 0 or stop == len(t) or t[start] < t_min:
            continue
        k = start + int(np.argmax(vz[start:stop] <= 0.0)) - 1  # last tick still rising
        tau = min(max(vz[k] / G, 0.0), DT)
        apexes.append(z[k] + vz[k] * tau - 0.5 * G * tau * tau)
    return apexes


def heading_velocity(log, ticks) -> np.ndarray:
    """CoM velocity (n, 2) in the joystick's heading frame."""
    yaw = log["joystick_yaw"][ticks]
    vx, vy = log["com_vel"][ticks, 0], log["com_vel"][ticks, 1]
    return np.column_stack((np.cos(yaw) * vx + np.sin(yaw) * vy, -np.sin(yaw) * vx + np.cos(yaw) * vy))


# --------------------------------------------------------------------------- closed loop
@pytest.mark.parametrize("tracker", ["projection", "direct", "qp"])
def test_default_scenario_runs_without_falling(tracker):
    result = run("default", tracker)
    assert result.summary["status"] == "ok", result.summary["reason"]
    assert result.summary["controller"] == "raibert"
    assert result.summary["duration"] == pytest.approx(12.0)
    assert result.summary["steps"] >= 24   # about one step per T_s + T_f = 0.45 s
    log = result.log
    assert np.all(np.isfinite(log["com_pos"])) and np.all(np.isfinite(log["com_td_target"]))
    assert log["com_pos"][:, 2].min() > 0.8   # it runs, it does not crouch (the push: 0.84 m)
    # the run turned with the joystick (heading 1.5 rad after the turn): the mean velocity of
    # the last second points along it
    assert log["joystick_yaw"][-1] == pytest.approx(1.5)
    mean_vel = log["com_vel"][log["t"] >= 11.0, :2].mean(axis=0)
    assert math.atan2(mean_vel[1], mean_vel[0]) == pytest.approx(1.5, abs=0.1)


def test_trackers_apply_the_same_leg_force():
    """The leg force is along the leg: the projection (29) and the QP leave it unchanged."""
    direct, projection, qp = (run("default", tracker).log for tracker in ("direct", "projection", "qp"))
    assert np.max(np.abs(projection["f_leg"] - direct["f_leg"])) < 1e-6
    assert np.max(np.abs(qp["f_leg"] - direct["f_leg"])) < 1e-3


def test_apex_height_within_2_cm_at_constant_speed():
    apexes = flight_apex_heights(run((1.0, 0.0, 8.0)).log, t_min=3.0)
    assert len(apexes) >= 10
    assert max(abs(h - APEX) for h in apexes) < 0.02


def test_vertical_hopping_lasts_the_design_stance_time():
    """Without sway, hopping in place is the vertical spring-mass hop that k was chosen for:
    T_s = 0.15 s (to the tick by which touch-down and lift-off are detected), apex 1.1 m."""
    from dataclasses import replace

    controller = load_controller("raibert")
    vertical = replace(controller, template=replace(controller.template, sway_offset=0.0))
    log = simulate(vertical, Scenario(duration=4.0), RunOptions(tracker="direct")).log
    durations = [(stop - start) * DT for start, stop in stances(log)[1:-1]]
    assert len(durations) >= 7
    assert max(abs(d - 0.15) for d in durations) <= 1.5 * DT
    apexes = flight_apex_heights(log, t_min=1.0)
    assert max(abs(h - APEX) for h in apexes) < 0.003
    assert np.max(np.abs(log["com_vel"][:, :2])) < 1e-9   # straight up and down


def test_hopping_in_place_with_sway():
    log = run((0.0, 0.0, 5.0)).log
    apexes = flight_apex_heights(log, t_min=1.0)
    assert max(abs(h - APEX) for h in apexes) < 0.01
    assert np.max(np.abs(log["com_vel"][:, 0])) < 1e-9   # no forward drift
    assert np.max(np.abs(log["com_vel"][:, 1])) > 0.3     # the lateral sway


@pytest.mark.parametrize("speed", [1.0, 2.0])
def test_mean_speed_tracks_the_joystick(speed):
    log = run((speed, 0.0, 10.0)).log
    # whole strides (left touch-down to left touch-down) after 4 s
    left = [start for start, _ in stances(log) if log["stance_leg"][start] == 0 and log["t"][start] > 4.0]
    first, last = left[0], left[-1]
    assert last - first > 3000
    mean_speed = (log["com_pos"][last, 0] - log["com_pos"][first, 0]) / (log["t"][last] - log["t"][first])
    assert abs(mean_speed - speed) < 0.1 * speed


def test_default_scenario_speed_tracks_the_joystick_before_the_turn():
    log = run("default").log
    k = (log["t"] >= 4.0) & (log["t"] < 5.0)   # 2 m/s straight
    forward = heading_velocity(log, np.flatnonzero(k))[:, 0].mean()
    assert abs(forward - 2.0) < 0.2


def test_foot_placement_law_at_every_touchdown():
    """x_f = v T_s / 2 + k_v (v - v_des), heading frame, from the logged CoM velocity at the
    first stance tick, T_s the previous stance's logged duration, v_des the joystick velocity
    with the sway reversal; the default scenario (acceleration, turn, push)."""
    log = run("default").log
    k_v = 0.18                                                   # raibert.placement_gain [s]
    sway_speed = 2.0 * SWAY / (2.0 * math.sqrt(2.0 * (APEX - R0) / G))   # 2 Delta / T_f0
    previous = 0.15                                              # template.stance_time [s]
    checked = 0
    for start, stop in stances(log):
        if stop == len(log["t"]):
            break
        leg = int(log["stance_leg"][start])
        yaw = float(log["joystick_yaw"][start])
        c, s = math.cos(yaw), math.sin(yaw)
        v = heading_velocity(log, [start])[0]
        v_des = np.array((log["cmd_vel"][start, 0],
                          log["cmd_vel"][start, 1] - (1.0 if leg == 0 else -1.0) * sway_speed))
        x_f = v * previous / 2.0 + k_v * (v - v_des)
        expected = np.array((c * x_f[0] - s * x_f[1], s * x_f[0] + c * x_f[1]))
        foot = log["foot_pos"][start, leg]
        assert foot[2] == 0.0
        np.testing.assert_allclose(foot[:2] - log["com_pos"][start, :2], expected, atol=1e-9)
        # the stance foot stays where it landed
        assert np.all(log["foot_pos"][start:stop, leg] == foot)
        previous = (stop - start) * DT
        checked += 1
    assert checked >= 24


def test_touchdown_at_rest_length_and_liftoff_when_the_leg_is_back_at_it():
    log = run((1.0, 0.0, 6.0)).log
    for start, stop in stances(log)[:-1]:
        leg = int(log["stance_leg"][start])
        foot = log["foot_pos"][start, leg]
        length = np.linalg.norm(log["com_pos"][start:stop + 1] - foot, axis=1)
        speed = np.linalg.norm(log["com_vel"][start])
        assert R0 - speed * DT - 1e-9 <= length[0] <= R0        # landed within one tick
        assert np.all(length[:-1] < R0)                          # shorter than r0 in stance
        assert length[-1] >= R0                                  # lift-off: back at r0
        force = np.linalg.norm(log["f_leg"][start:stop], axis=1)
        assert force[-1] < 0.05 * force.max()                    # the force has fallen to ~0
        assert np.all(np.linalg.norm(log["f_leg"][stop:stop + 5], axis=1) == 0.0)
        # along the leg, pushing
        axis = (log["com_pos"][start:stop] - foot) / length[:-1, None]
        np.testing.assert_allclose(log["f_leg"][start:stop], force[:, None] * axis, atol=1e-6)


def test_lateral_sway_alternates_like_bid():
    """Left touch-downs land the CoM to the left of right touch-downs, about 2 Delta x_com,TD
    apart (the gain is close to dead-beat laterally)."""
    log = run((1.0, 0.0, 8.0)).log
    starts = [start for start, _ in stances(log) if log["t"][start] > 3.0]
    y = log["com_pos"][starts, 1]
    legs = log["stance_leg"][starts]
    gaps = np.where(legs[1:] == 1, y[:-1] - y[1:], y[1:] - y[:-1])   # left minus right
    assert np.all(gaps > 0)
    assert np.mean(gaps) == pytest.approx(2 * SWAY, abs=0.015)


def test_com_td_target_is_the_ballistic_prediction_from_liftoff():
    """In a force-free flight the CoM lands where the lift-off prediction said (to the one tick
    the touch-down is detected late); the push of the default scenario shows up as an error."""
    log = run((1.0, 0.0, 6.0)).log
    for start, _ in stances(log)[1:]:
        error = np.linalg.norm(log["com_pos"][start] - log["com_td_target"][start - 1])
        assert error <= np.linalg.norm(log["com_vel"][start]) * DT + 1e-6
    pushed = run("default").log
    errors = {round(float(pushed["t"][start]), 3): np.linalg.norm(
        pushed["com_pos"][start] - pushed["com_td_target"][start - 1]) for start, _ in stances(pushed)[1:]}
    after_push = [e for t, e in errors.items() if 9.5 < t < 10.3]
    assert max(after_push) > 0.02


def test_planned_path_is_recorded_for_the_viewer():
    log = run((1.0, 0.0, 1.5), record_plan=True).log
    assert log["com_plan"].shape[1:] == (40, 3)
    assert np.all(np.isfinite(log["com_plan"]))
    # it starts at the CoM and stays above the floor
    np.testing.assert_allclose(log["com_plan"][:, 0], log["com_pos"], atol=1e-12)
    assert log["com_plan"][:, :, 2].min() > 0.5


# --------------------------------------------------------------------------- tuning
def spring_mass_stance_time(stiffness: float, drop: float, h: float = 1e-6) -> float:
    """Stance time of a vertical spring-mass hop, integrated numerically (RK4)."""
    def acc(z):
        return stiffness / MASS * (R0 - z) - G
    z, v, t = R0, -math.sqrt(2 * G * drop), 0.0
    while True:
        k1v, k1z = acc(z), v
        k2v, k2z = acc(z + 0.5 * h * k1z), v + 0.5 * h * k1v
        k3v, k3z = acc(z + 0.5 * h * k2z), v + 0.5 * h * k2v
        k4v, k4z = acc(z + h * k3z), v + h * k3v
        z_next = z + h / 6 * (k1z + 2 * k2z + 2 * k3z + k4z)
        v_next = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if z_next >= R0 and v_next > 0:
            return t + h * (R0 - z) / (z_next - z)
        z, v, t = z_next, v_next, t + h


def test_leg_stiffness_gives_the_paper_stance_time():
    from bid_wbc.baseline.params import vertical_stance_time

    k = load_controller("raibert").raibert.leg_stiffness
    numeric = spring_mass_stance_time(k, APEX - R0)
    assert numeric == pytest.approx(0.15, abs=2e-4)
    assert vertical_stance_time(MASS, G, k, APEX - R0) == pytest.approx(numeric, abs=1e-5)


def test_shipped_controller_values():
    controller = load_controller("raibert")
    paper = load_controller("paper").template
    t = controller.template
    assert controller.kind == "raibert" and load_controller("paper").kind == "bid"
    assert (t.mass, t.apex_height, t.stance_time, t.sway_offset) == \
        (paper.mass, paper.apex_height, paper.stance_time, paper.sway_offset)
    assert t.touchdown_height == controller.raibert.leg_length == paper.touchdown_height
    assert controller.wbc == load_controller("paper").wbc


# --------------------------------------------------------------------------- errors
def write_variant(tmp_path: Path, old: str, new: str) -> Path:
    text = RAIBERT.read_text()
    assert old in text
    path = tmp_path / "variant.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("old, new, field", [
    ("placement_gain = 0.18", "placement_gain = -0.1", "raibert.placement_gain"),
    ("leg_stiffness = 30350.0", "leg_stiffness = -30350.0", "raibert.leg_stiffness"),
    ("leg_stiffness = 30350.0", "leg_stiffness = 500.0", "raibert.leg_stiffness"),   # too soft
    ("leg_stiffness = 30350.0", "", "raibert.leg_stiffness"),                        # missing
    ("leg_length = 1.0", "leg_length = 1.2", "raibert.leg_length"),                  # >= apex
    ("leg_length = 1.0", "leg_length = 0.0", "raibert.leg_length"),
    ("placement_gain = 0.18", "placement_gain = nan", "raibert.placement_gain"),
    ("placement_gain = 0.18", "placement_gain = \"fast\"", "raibert.placement_gain"),
    ("placement_gain = 0.18", "placement_gain = 0.18\nthrust = 1.0", "raibert.thrust"),
    ("swing_height = 0.15", "swing_height = 0.15\ncmp_nodes = 16", "template.cmp_nodes"),
    ("swing_height = 0.15", "swing_height = 0.15\ntouchdown_height = 1.0", "template.touchdown_height"),
    ("stance_time = 0.15", "stance_time = -0.15", "template.stance_time"),
    ("\n[raibert]\n", "\n[raibert.gains]\n", "raibert.gains"),
])
def test_bad_config_values_name_the_field(tmp_path, old, new, field):
    path = write_variant(tmp_path, old, new)
    with pytest.raises(ConfigError) as info:
        load_controller(path)
    assert info.value.field == field, info.value
    assert str(path) in str(info.value)


def test_gains_built_in_code_are_checked_too():
    from dataclasses import replace

    from bid_wbc.baseline import RaibertParams

    with pytest.raises(ConfigError) as info:
        RaibertParams(placement_gain=-0.5)
    assert info.value.field == "raibert.placement_gain"
    controller = load_controller("raibert")
    longer = replace(controller, raibert=replace(controller.raibert, leg_length=1.5))
    with pytest.raises(ConfigError) as info:
        simulate(longer, Scenario(duration=0.1), RunOptions(tracker="direct"))
    assert info.value.field == "raibert.leg_length"


def test_cli_runs_raibert_and_rejects_bad_values(tmp_path, capsys):
    assert main(["run", "--controller", "raibert", "--no-qp", "--duration", "1", "--json"]) == 0
    out = capsys.readouterr().out
    assert '"controller": "raibert"' in out and '"status": "ok"' in out
    bad = write_variant(tmp_path, "placement_gain = 0.18", "placement_gain = -1.0")
    out_dir = tmp_path / "out"
    assert main(["run", "--controller", str(bad), "--out", str(out_dir)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bid-wbc: error: raibert.placement_gain = -1.0")
    assert not out_dir.exists()


def test_two_feet_on_a_multibody_robot_is_refused_before_anything_runs():
    """A multibody robot runs the Raibert baseline on alternating legs only
    (tests/test_multibody_raibert.py runs it)."""
    with pytest.raises(ConfigError) as info:
        simulate("raibert", Scenario(duration=0.1), RunOptions(robot="biped3d", gait="two_feet"))
    assert info.value.field == "template.gait"
