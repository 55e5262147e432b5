"""Stance replanning (``template.replan_stance``), each check against an independent computation:
the feed-forward run, the five boundary conditions solved as a linear system, the ballistic
flight of the logged take-off state, and runs with and without the option."""
from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

from bid_wbc.analysis import phase_intervals
from bid_wbc.config import TemplateParams, load_controller, template_from_table
from bid_wbc.errors import ConfigError
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario
from bid_wbc.sim import ForceWindow
from bid_wbc.template import CmpNodes, Joystick, plan_stance
from bid_wbc.template.polynomials import acceleration_row, position_row, velocity_row
from bid_wbc.template.replan import push_only, replan_stance, replanning
from conftest import G

APEX = 1.1  # Delta z_apex,des of the paper's controller [m]
Z_TD = 1.0  # Delta z_TD,des [m]


def controller(replan: bool):
    cfg = load_controller("paper")
    return replace(cfg, template=replace(cfg.template, replan_stance=replan)) if replan else cfg


@functools.lru_cache(maxsize=None)
def run(replan: bool, tracker: str, duration: float, pushes: tuple = ()):
    scenario = Scenario(duration=duration, joystick=JoystickSchedule.constant(1.0, 0.0, 0.0),
                        pushes=pushes, name="replan")
    return simulate(controller(replan), scenario, RunOptions(tracker=tracker))


def test_off_by_default():
    assert TemplateParams().replan_stance is False
    assert load_controller("paper").template.replan_stance is False


@pytest.mark.parametrize("value", [1, 0, "true", None, 1.0])
def test_replan_stance_must_be_a_bool(value):
    with pytest.raises(ConfigError) as err:
        template_from_table({"mass": 50.0, "apex_height": 1.1, "touchdown_height": 1.0,
                             "stance_time": 0.15, "sway_offset": 0.06, "apex_td_min": 0.05,
                             "replan_stance": value}, "x.toml")
    assert err.value.field == "template.replan_stance"
    assert err.value.source == "x.toml"
    with pytest.raises(ConfigError, match="template.replan_stance"):
        TemplateParams(replan_stance=value)


def test_replan_stance_read_from_toml(tmp_path):
    text = (load_controller("paper").path.read_text()
            .replace('first_stance_leg = "left"', 'first_stance_leg = "left"\nreplan_stance = true'))
    path = tmp_path / "replanning.toml"
    path.write_text(text)
    assert load_controller(path).template.replan_stance is True


def _paper_plan():
    params = load_controller("paper").template
    nodes = CmpNodes(params.stance_time, params.cmp_nodes)
    joystick = Joystick(vel=np.array([1.0, 0.0]))

    def target(t_td, leg):
        return joystick.touchdown_target(t_td, leg, params.sway_offset)

    return params, plan_stance(params, nodes, 0, 0.0, np.array([0.1, 0.02, 0.98]),
                               np.array([1.2, -0.1, -1.3]), target)


def test_replan_meets_the_five_conditions_of_a_linear_solve():
    """The replan equals the polynomial solved from its conditions as a linear system: measured
    position and velocity at t_s, take-off position, velocity and acceleration at T_s, p5 kept."""
    params, plan = _paper_plan()
    T, t_s = params.stance_time, 0.061
    pos = plan.coeffs @ position_row(t_s) + np.array([3e-3, -2e-3, -4e-3])
    vel = plan.coeffs @ velocity_row(t_s) + np.array([-0.05, 0.02, -0.1])
    new = replan_stance(plan, t_s, pos, vel, (plan.coeffs @ position_row(t_s),
                                                plan.coeffs @ velocity_row(t_s)))
    rows = np.array([position_row(t_s), velocity_row(t_s), position_row(T), velocity_row(T),
                     acceleration_row(T)])[:, :5]
    for axis in range(3):
        p5 = plan.coeffs[axis, 5]
        rhs = np.array([pos[axis], vel[axis], plan.takeoff_pos[axis], plan.takeoff_vel[axis],
                        -G if axis == 2 else 0.0])
        rhs -= p5 * np.array([position_row(t_s)[5], velocity_row(t_s)[5], position_row(T)[5],
                              velocity_row(T)[5], acceleration_row(T)[5]])
        expected = np.append(np.linalg.solve(rows, rhs), p5)
        assert np.allclose(new.coeffs[axis], expected, rtol=1e-9, atol=1e-9), axis
    assert new.coeffs[2, 5] == 0.0  # the vertical polynomial stays a quartic
    # take-off state, foot and next touch-down target are the touch-down plan's
    assert np.array_equal(new.takeoff_pos, plan.takeoff_pos) and np.array_equal(new.foot, plan.foot)
    assert np.allclose(new.coeffs @ position_row(T), plan.takeoff_pos, atol=1e-12)
    assert np.allclose(new.coeffs @ velocity_row(T), plan.takeoff_vel, atol=1e-10)


def test_freeze_and_push_only():
    T, dt = 0.15, 1e-3
    ticks = [k for k in range(150) if replanning(k * dt, T, dt)]
    assert ticks[0] == 1 and ticks[-1] == 134  # not at touch-down; the last 15 ticks (10 %) frozen
    # a coarse tick: the last 5 ticks (of 15) are frozen, more than 10 % of the stance
    assert [k for k in range(15) if replanning(k * 0.01, T, 0.01)] == list(range(1, 10))
    weight = np.array([0.0, 0.0, -490.5])
    assert np.array_equal(push_only(np.array([10.0, 0.0, -500.0]), weight), weight)
    f = np.array([10.0, 0.0, 100.0])
    assert push_only(f, weight) is f


def test_unperturbed_path_equals_feed_forward():
    """With the template's force applied as planned, replanning changes nothing: the CoM path of
    the replanned run is the feed-forward run's to 1e-6 m (it is to about 1e-12 m)."""
    ff, rp = run(False, "direct", 4.0), run(True, "direct", 4.0)
    assert ff.summary["status"] == rp.summary["status"] == "ok"
    assert ff.summary["steps"] == rp.summary["steps"] >= 8
    assert np.array_equal(ff.log["phase"], rp.log["phase"])
    assert np.max(np.abs(ff.log["com_pos"] - rp.log["com_pos"])) < 1e-6


def _pushed_stance(log, t_push):
    """(first flight tick after the stance in which the push starts, that stance's start)."""
    for stance in phase_intervals(log["phase"], 1):
        if log["t"][stance.start] <= t_push < log["t"][stance.stop]:
            return stance.stop, stance.start
    raise AssertionError("no stance at the push")


def _ballistic_targets(log, k):
    """Apex [m] and the CoM position (2,) at Delta z_TD of the ballistic flight from row k (None
    when the flight stays below Delta z_TD)."""
    z, zdot = log["com_pos"][k, 2], log["com_vel"][k, 2]
    apex = z + zdot**2 / (2.0 * G)
    if apex < Z_TD:
        return apex, None
    t_f = (zdot + np.sqrt(zdot**2 + 2.0 * G * (z - Z_TD))) / G
    return apex, log["com_pos"][k, :2] + log["com_vel"][k, :2] * t_f


@pytest.mark.parametrize("force", [(0.0, 80.0, -400.0), (0.0, 0.0, 400.0), (-100.0, 0.0, 0.0)])
def test_push_in_stance_reaches_the_planned_takeoff(force):
    """A push during the first 2/3 of a stance: the replanned stance takes off with the state that
    the touch-down plan chose (ballistic apex of the logged take-off state = the design apex,
    its next touch-down at the planned CoM position); the feed-forward stance misses both."""
    t0 = float(run(False, "direct", 3.0).log["t"][2323])  # a stance start of the quiet run
    assert run(False, "direct", 3.0).log["phase"][2323] == 1
    pushes = (ForceWindow(force, t0 + 0.02, t0 + 0.10),)
    misses = {}
    for replan in (False, True):
        log = run(replan, "direct", 3.0, pushes).log
        k, start = _pushed_stance(log, t0 + 0.02)
        assert log["t"][k] - log["t"][start] == pytest.approx(0.15)  # k: the take-off state
        apex, td_pos = _ballistic_targets(log, k)
        planned_td = log["com_td_target"][k - 1, :2]  # what the stance planned at touch-down
        misses[replan] = (abs(apex - APEX),
                          np.inf if td_pos is None else np.linalg.norm(td_pos - planned_td))
    assert misses[True][0] < 1e-4 and misses[True][1] < 1e-4
    assert max(misses[False]) > 0.05  # 6-17 cm
    assert max(misses[False]) > 100.0 * max(misses[True])


def test_downward_limit_above_1100_N_with_replanning():
    """The reproduction's downward-force setting (12 s at 1 m/s, the force from 4 s to 8 s,
    projection (29)): 1,100 N is survived with stance replanning and not without."""
    from bid_wbc.reproduce.common import constant_run, paper_controller

    push = (0.0, 0.0, -1100.0)
    ff = constant_run(1.0, 12.0, push, (4.0, 8.0), controller=paper_controller())
    rp = constant_run(1.0, 12.0, push, (4.0, 8.0), controller=paper_controller(replan_stance=True))
    assert ff.summary["status"] == "fell"
    assert rp.summary["status"] == "ok", rp.summary["reason"]
    assert rp.summary["duration"] == pytest.approx(12.0)
