"""Stance time over speed (``template.stance_time_schedule``, bid_wbc.template.timing): the
schedule's values, the planner's stances, and the checks of the setting."""
from __future__ import annotations

import numpy as np
import pytest

from bid_wbc.config import TemplateParams, template_from_table
from bid_wbc.errors import ConfigError
from bid_wbc.template import BidPlanner
from bid_wbc.template.horizontal import CmpNodes
from bid_wbc.template.stance import VerticalMemo
from bid_wbc.template.steering import Joystick
from bid_wbc.template.timing import StanceTiming, scheduled

SCHEDULE = ((3.5, 0.15), (4.5, 0.13))


@pytest.mark.parametrize("speed, expected", [(0.0, 0.15), (3.5, 0.15), (4.0, 0.14),
                                             (4.25, 0.135), (4.5, 0.13), (7.0, 0.13)])
def test_the_schedule_is_linear_between_its_pairs_and_constant_beyond(speed, expected):
    assert scheduled(SCHEDULE, speed) == pytest.approx(expected, abs=1e-12)


def test_without_a_schedule_or_on_its_first_value_every_stance_plans_as_the_paper():
    """The planner's own params, nodes and memo (the same objects: the same plan to the bit)
    without a schedule, and with one where it gives ``stance_time``."""
    for schedule in (None, SCHEDULE):
        params = TemplateParams(stance_time_schedule=schedule)
        nodes = CmpNodes(params.stance_time, params.cmp_nodes)
        memo = VerticalMemo(params, nodes)
        timing = StanceTiming(params, nodes, memo, 0.001)
        for vel in ((0.0, 0.0, -1.0), (3.0, 1.0, -1.0), (3.5, 0.0, -1.0)):
            chosen = timing.for_velocity(np.array(vel))
            assert chosen[0] is params and chosen[1] is nodes and chosen[2] is memo


def test_a_fast_stance_gets_its_own_stance_time_rounded_to_control_periods():
    params = TemplateParams(stance_time_schedule=SCHEDULE)
    nodes = CmpNodes(params.stance_time, params.cmp_nodes)
    timing = StanceTiming(params, nodes, VerticalMemo(params, nodes), 0.001)
    fast, fast_nodes, fast_memo = timing.for_velocity(np.array((3.0, 2.9, -1.0)))  # 4.17 m/s
    assert fast.stance_time == 0.137 and fast_nodes.stance_time == 0.137
    assert fast_memo.params is fast and fast_memo.nodes is fast_nodes
    assert timing.for_velocity(np.array((4.17, 0.0, -1.0)))[0] is fast  # built once
    assert timing.for_velocity(np.array((6.0, 0.0, -1.0)))[0].stance_time == 0.13


def test_a_scheduled_stance_is_dead_beat_with_its_own_stance_time():
    """A flight replan of the planner at 5 m/s plans the next stance with T_s = 0.13 s, and its
    polynomials reach the next touch-down target: the take-off state at t_s = 0.13 s, flown
    ballistically for the plan's T_f, lands on ``target_next`` (18) to round-off."""
    params = TemplateParams(stance_time_schedule=SCHEDULE, sway_offset=0.0)
    planner = BidPlanner(params, 0.001, Joystick(vel=np.array((5.0, 0.0))))
    first, second = planner.replan_flight(0.0, np.array((0.0, 0.0, 1.05)),
                                          np.array((5.0, 0.0, -0.5)))
    assert first.stance_time == 0.13
    t = first.stance_time
    rows = np.array([t ** k for k in range(6)])
    d_rows = np.array([k * t ** (k - 1) if k else 0.0 for k in range(6)])
    takeoff, takeoff_vel = first.coeffs @ rows, first.coeffs @ d_rows
    np.testing.assert_allclose(takeoff, first.takeoff_pos, atol=1e-12)
    landing = takeoff[:2] + takeoff_vel[:2] * first.flight_time
    np.testing.assert_allclose(landing, first.target_next, atol=1e-9)
    g = params.gravity
    z = takeoff[2] + takeoff_vel[2] * first.flight_time - 0.5 * g * first.flight_time ** 2
    assert z == pytest.approx(params.z_floor + first.dz_touchdown, abs=1e-9)


@pytest.mark.parametrize("schedule", [[[4.5, 0.13], [3.5, 0.15]], [[1.0, 0.0]], [], "fast",
                                      [[1.0, 0.15, 2.0]], [[-1.0, 0.15]], [[1.0, True]]])
def test_a_bad_schedule_is_one_line_naming_the_key(schedule):
    table = {"mass": 50.0, "apex_height": 1.1, "touchdown_height": 1.0, "stance_time": 0.15,
             "sway_offset": 0.0, "apex_td_min": 0.05, "stance_time_schedule": schedule}
    with pytest.raises(ConfigError) as error:
        template_from_table(table, "c.toml")
    message = str(error.value)
    assert "template.stance_time_schedule" in message and "\n" not in message
