"""Closed-loop acceptance of the template on the paper's point mass (dt = 1 ms, paper parameters).

Every check measures the logged motion with the ballistic equations (bid_wbc.analysis), not the
planner's own predictions.  The checks run with the projection (29) and with the whole-body QP.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from bid_wbc.analysis import flight_apexes, phase_intervals, sway_target, touchdown_crossings
from conftest import G, assert_finite_log, cached_run

PIPELINES = ["projection", "qp"]
Z_TD = 1.0
SWAY = 0.06


def td_errors(run):
    return [np.linalg.norm(c.pos[:2] - sway_target(c, SWAY)) for c in touchdown_crossings(run.log, Z_TD, G)]


@pytest.mark.parametrize("tracker", ["direct"] + PIPELINES)
def test_dead_beat_apex_and_touchdown(tracker):
    run = cached_run(tracker, 8.0)
    assert run.summary["status"] == "ok"
    apexes = flight_apexes(run.log, G)  # flights 2, 3, ... (flight 1 is the initial drop)
    assert len(apexes) >= 15
    assert np.max(np.abs(apexes[1:] - 1.1)) < 0.5e-3  # from the 3rd flight on
    errors = td_errors(run)
    tolerance = 0.5e-3 if tracker == "direct" else 5e-3
    assert max(errors[2:]) < tolerance


@pytest.mark.parametrize("tracker", ["direct"] + PIPELINES)
def test_leg_force_vanishes_at_touchdown_and_takeoff(tracker):
    log = cached_run(tracker, 8.0).log
    stances = [s for s in phase_intervals(log["phase"], 1) if s.stop < len(log["t"])]
    assert len(stances) >= 15
    for start, stop in stances:
        force = log["f_leg"][start:stop]
        assert stop - start == 150  # T_s / dt ticks
        peak = np.max(np.linalg.norm(force, axis=1))
        assert peak > 1000.0
        assert np.all(np.abs(force[0]) < 0.02 * peak)
        assert np.all(np.abs(force[-1]) < 0.02 * peak)


@pytest.mark.parametrize("tracker", PIPELINES)
def test_applied_leg_force_is_along_the_leg(tracker):
    log = cached_run(tracker, 8.0).log
    stance = log["stance_leg"] >= 0
    force = log["f_leg"][stance]
    leg = log["com_pos"][stance] - log["foot_pos"][stance, log["stance_leg"][stance]]
    cross = np.linalg.norm(np.cross(force, leg), axis=1)
    dot = np.einsum("ij,ij->i", force, leg)
    angle = np.arctan2(cross, np.abs(dot))
    assert np.max(angle[np.linalg.norm(force, axis=1) > 1e-6]) < 1e-9
    assert np.all(dot >= -1e-9)  # the leg pushes


@pytest.mark.parametrize("tracker", ["direct"] + PIPELINES)
def test_foot_targets_alternate_sides_of_the_nominal_path(tracker):
    log = cached_run(tracker, 8.0).log
    assert_finite_log(log)
    assert np.all(np.isfinite(log["foot_targets"]))
    sides = []
    for start, _ in phase_intervals(log["phase"], 1)[1:]:
        leg = log["stance_leg"][start]
        foot = log["foot_pos"][start, leg, :2]
        yaw = log["joystick_yaw"][start]
        lateral = (foot - log["joystick_pos"][start]) @ np.array([-math.sin(yaw), math.cos(yaw)])
        sides.append(np.sign(lateral))
        assert lateral * (1 if leg == 0 else -1) > 0.03  # left foot left of the path, right right
    assert np.all(np.diff(sides) != 0)
    # the two logged targets belong to different legs and the next one is where the foot lands
    assert np.all(log["target_legs"][:, 0] != log["target_legs"][:, 1])
    for start, _ in phase_intervals(log["phase"], 1):
        if start > 0:
            np.testing.assert_allclose(log["foot_pos"][start, log["stance_leg"][start]],
                                       log["foot_targets"][start - 1, 0], atol=2e-3)


@pytest.mark.parametrize("tracker", PIPELINES)
def test_turning_follows_the_nominal_arc(tracker):
    run = cached_run(tracker, 10.0, 1.5, 0.0, 0.5)
    assert run.summary["status"] == "ok"
    errors = td_errors(run)
    assert len(errors) > 15
    assert max(errors[3:]) < 0.02
    assert abs(run.log["joystick_yaw"][-1] - 0.5 * run.log["t"][-1]) < 1e-9


def td_states(run, after: float):
    """Touch-down states relative to the nominal target, per leg, after time ``after``."""
    states = {0: [], 1: []}
    for c in touchdown_crossings(run.log, Z_TD, G):
        if c.t > after:
            states[c.leg].append(np.r_[c.pos[:2] - sway_target(c, SWAY), c.vel])
    return states


@pytest.mark.parametrize("tracker", PIPELINES)
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_constant_force_then_return_to_the_limit_cycle(tracker, axis):
    force = [0.0, 0.0, 0.0]
    force[axis] = -50.0
    run = cached_run(tracker, 14.0, 2.0, 0.0, 0.0, (tuple(force), 4.0, 8.0))
    base = cached_run(tracker, 14.0, 2.0)
    assert run.summary["status"] == "ok" and base.summary["status"] == "ok"
    during = td_states(run, 6.0)
    reference = td_states(base, 10.0)
    perturbed = td_states(run, 10.0)
    for leg in (0, 1):
        cycle = reference[leg][-1]
        # during the push the touch-down states are off the unperturbed cycle...
        if axis < 2:
            assert np.max(np.abs(during[leg][0][:2] - cycle[:2])) > 5e-3
        # ...and after it they are back on it within 1 mm (and 1 mm/s)
        for state in perturbed[leg]:
            assert np.max(np.abs(state[:2] - cycle[:2])) < 1e-3
            assert np.max(np.abs(state[2:] - cycle[2:])) < 1e-3


@pytest.mark.parametrize("tracker", PIPELINES)
@pytest.mark.parametrize("force", [(0.0, 10000.0, 0.0), (0.0, 0.0, -700.0)])
def test_robust_to_large_constant_forces(tracker, force):
    run = cached_run(tracker, 10.0, 2.0, 0.0, 0.0, (force, 4.0, 8.0))
    assert run.summary["status"] == "ok", run.summary["reason"]
    assert run.summary["ticks"] == 10000
    assert_finite_log(run.log)
    stance_after = phase_intervals(run.log["phase"], 1)
    assert sum(1 for s, _ in stance_after if run.log["t"][s] > 8.5) >= 2  # still stepping after
    if force[1]:
        assert run.summary["max_leg_length"] > 10.0  # legs become tens of metres long


def test_swing_feet_lift_and_land_on_time():
    """Swing splines: the foot leaves the floor, rises about the lift height and is back on the
    floor, at the target, at the touch-down."""
    log = cached_run("projection", 8.0).log
    lift = 0.15
    stances = phase_intervals(log["phase"], 1)
    for (s0, s1), (n0, _) in zip(stances[1:], stances[2:]):
        leg = log["stance_leg"][n0]
        swing = log["foot_pos"][s0:n0, leg]  # the other leg's stance and the flights around it
        heights = swing[:, 2]
        assert abs(heights.max() - lift) < 0.01
        assert heights.min() >= -1e-12
        assert log["foot_pos"][n0, leg, 2] == 0.0
        # continuous: no jumps above the speed of a swing foot at 1 kHz
        assert np.max(np.linalg.norm(np.diff(swing, axis=0), axis=1)) < 0.05


def test_other_control_periods_run():
    from bid_wbc.run import simulate, RunOptions
    from bid_wbc.scenario import JoystickSchedule, Scenario

    scenario = Scenario(duration=4.0, dt=0.002, joystick=JoystickSchedule.constant(1.0, 0.0, 0.0))
    run = simulate("paper", scenario, RunOptions(tracker="projection"))
    assert run.summary["status"] == "ok" and run.summary["ticks"] == 2000
    stances = [s for s in phase_intervals(run.log["phase"], 1) if s.stop < 2000]
    assert all(stop - start == 75 for start, stop in stances)
    apexes = flight_apexes(run.log, G)
    assert np.max(np.abs(apexes[2:] - 1.1)) < 1e-3


def test_flight_replanning_follows_a_push_and_is_steady_without_one():
    """Continuous replanning (Sec. III-F): in an unperturbed flight the next foot target stays
    put; under a push it moves on every flight tick."""
    base = cached_run("projection", 8.0).log
    pushed = cached_run("projection", 8.0, 2.0, 0.0, 0.0, ((0.0, 200.0, 0.0), 4.0, 4.3)).log
    for log, moving in ((base, False), (pushed, True)):
        flights = [f for f in phase_intervals(log["phase"], 0)
                   if log["t"][f.start] > 4.0 and f.stop - f.start > 50][:1]
        start, stop = flights[0]
        target = log["foot_targets"][start:stop, 0, 1]  # lateral coordinate of the next target
        steps = np.abs(np.diff(target))
        if moving:
            pushed_ticks = log["f_ext"][start + 1:stop, 1] > 0
            assert np.count_nonzero(pushed_ticks) > 20
            assert np.all(steps[pushed_ticks] > 1e-7)
        else:
            assert np.max(steps) < 1e-9
