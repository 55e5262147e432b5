"""Terrain acceptance (point mass, controllers/paper.toml, projection (29) as in the paper's
figures): stairs, stepping stones, a box jump, the flat floor unchanged, the floor fault, and
the validation of ``[terrain]`` tables.  Everything is measured from the log and the terrain
geometry, not from the planner's internals."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bid_wbc.errors import ConfigError
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import load_scenario, scenario_from_dict
from bid_wbc.sim.faults import Faults
from bid_wbc.template.swing import swing_values
from bid_wbc.terrain import Terrain, terrain_from_table

ROOT = Path(__file__).resolve().parents[1]
OPTIONS = RunOptions(tracker="projection")
APEX = 1.1  # Delta z_apex,des of controllers/paper.toml [m]


def touchdowns(log) -> np.ndarray:
    """Ticks at which a stance starts."""
    leg = log["stance_leg"]
    return np.flatnonzero((leg[1:] >= 0) & (leg[:-1] < 0)) + 1


def stance_feet(log) -> np.ndarray:
    """(n, 3) the stance foot at each touch-down [m]."""
    leg = log["stance_leg"]
    return np.array([log["foot_pos"][k, leg[k]] for k in touchdowns(log)])


def flight_apexes(log) -> list[float]:
    """Highest CoM of the flight after each stance [m] (None for a flight cut by the end)."""
    leg, z = log["stance_leg"], log["com_pos"][:, 2]
    starts = touchdowns(log)
    apexes = []
    for k, k_next in zip(starts, list(starts[1:]) + [None]):
        flight = np.flatnonzero(leg[k:k_next] < 0) + k
        apexes.append(float(z[flight].max()) if k_next is not None and len(flight) else None)
    return apexes


def steps_edges(terrain: Terrain) -> np.ndarray:
    return np.array(sorted({x for x0, x1, _ in terrain.steps for x in (x0, x1)}))


@pytest.fixture(scope="module")
def stairs():
    scenario = load_scenario("stairs_up_down")
    return scenario, simulate("paper", scenario, OPTIONS)


def test_stairs_no_fall_and_feet_on_treads(stairs):
    scenario, result = stairs
    terrain = scenario.terrain
    assert result.summary["status"] == "ok", result.summary["reason"]
    feet = stance_feet(result.log)
    edges = steps_edges(terrain)
    heights = [s[2] for s in terrain.steps]
    # the run climbs all ten steps and comes down again
    assert max(heights) == pytest.approx(1.0) and feet[:, 2].max() == pytest.approx(1.0)
    assert feet[-1, 2] == 0.0 and feet[:, 0].max() > edges.max()
    for foot in feet:
        assert abs(foot[2] - terrain.height(foot[0], foot[1])) < 1e-9  # on the ground under it
        assert np.min(np.abs(edges - foot[0])) >= 0.02, foot  # 2 cm in from every edge


def test_stairs_apex_as_planned(stairs):
    """From the 2nd step on, each flight's apex is within 5 mm of its planned apex: Delta
    z_apex,des = 1.1 m above the higher of the two grounds the flight joins (the tread under the
    stance foot before it and the one under the foot after it)."""
    _, result = stairs
    feet = stance_feet(result.log)
    apexes = flight_apexes(result.log)
    errors = []
    for i in range(1, len(feet) - 1):
        planned = APEX + max(feet[i, 2], feet[i + 1, 2])
        errors.append(apexes[i] - planned)
    assert len(errors) > 25
    assert np.max(np.abs(errors)) < 0.005, np.max(np.abs(errors))


def test_stepping_stones_every_foot_on_its_stone():
    scenario = load_scenario("stepping_stones")
    stones = scenario.terrain.patches
    assert len(stones) == 30
    xs = np.array([s.centre[0] for s in stones])
    assert np.all((np.diff(xs) >= 0.5) & (np.diff(xs) <= 0.9))
    assert max(abs(s.centre[1]) for s in stones) <= 0.15
    assert max(abs(s.height) for s in stones) <= 0.1 and all(s.radius == 0.1 for s in stones)
    result = simulate("paper", scenario, OPTIONS)
    assert result.summary["status"] == "ok", result.summary["reason"]
    feet = stance_feet(result.log)
    visited = []
    for foot in feet:
        distance = [np.hypot(foot[0] - s.centre[0], foot[1] - s.centre[1]) for s in stones]
        i = int(np.argmin(distance))
        assert distance[i] <= stones[i].radius, (foot, i, distance[i])
        assert foot[2] == pytest.approx(stones[i].height, abs=1e-9)
        visited.append(i)
    assert visited[-1] == 29 and sorted(set(visited)) == list(range(30))  # every stone, in order
    assert visited == sorted(visited)
    assert result.log["com_pos"][-1, 2] > stones[-1].height + 0.8  # still running, on the last
    assert result.summary["max_leg_length"] < 1.3


def test_stepping_stones_sized_for_a_sole():
    """examples/scenarios/stepping_stones_sole.toml: 40 seeded 0.30 x 0.20 m rectangles after a
    start platform, 0.10-0.25 m apart edge to edge (measured here from the centres and sizes).
    The point mass runs it from standing, running up on the platform: every stance foot at
    least the margin inside the stone under it, the stones taken in order, the last one reached.
    (biped3d falls at 8.8 s, after the 14th stone, docs/terrain.md.)"""
    scenario = load_scenario("stepping_stones_sole")
    platform, *stones = scenario.terrain.patches
    assert platform.half == pytest.approx((1.655, 0.3)) and len(stones) == 40
    assert all(stone.half == (0.15, 0.1) for stone in stones)
    xs = np.array([stone.centre[0] for stone in stones])
    edge_gaps = np.diff(xs) - 0.30
    assert edge_gaps.min() >= 0.10 - 1e-12 and edge_gaps.max() <= 0.25 + 1e-12
    assert edge_gaps.max() > 0.22 and edge_gaps.min() < 0.13  # the range is used
    assert max(abs(stone.centre[1]) for stone in stones) <= 0.15
    assert max(abs(stone.height) for stone in stones) <= 0.1
    result = simulate("paper", scenario, OPTIONS)
    assert result.summary["status"] == "ok", result.summary["reason"]
    visited = []
    for foot in stance_feet(result.log):
        inside = [min(s.half[0] - abs(foot[0] - s.centre[0]), s.half[1] - abs(foot[1] - s.centre[1]))
                  for s in [platform, *stones]]
        i = int(np.argmax(inside))
        assert inside[i] >= scenario.terrain.margin - 1e-9, (foot, i, inside[i])
        assert foot[2] == pytest.approx([platform, *stones][i].height, abs=1e-9)
        visited.append(i)
    assert visited == sorted(visited) and sorted(set(visited)) == list(range(41))  # each, in order


def test_stepping_stones_too_fast_falls_with_a_reason():
    """At 1.4 m/s a 0.5 m gap needs a flight shorter than Delta_apex,TD,min allows: the run
    loses the stones and ends with a reason instead of running away."""
    scenario = load_scenario("stepping_stones")
    fast = scenario.with_overrides(joystick=scenario.joystick.overridden(speed=(1.4, 0.0)),
                                   com_vel=(1.4, 0.0, 0.0), duration=8.0)
    result = simulate("paper", fast, OPTIONS)
    assert result.summary["status"] == "fell"
    assert "on terrain" in result.summary["reason"] or "stones" in result.summary["reason"]


def test_box_jump_no_fall():
    scenario = load_scenario("box_jump")
    box = scenario.terrain.patches[0]
    assert box.height == 0.3 and 2 * box.half[0] == 2.0
    result = simulate("paper", scenario, OPTIONS)
    assert result.summary["status"] == "ok", result.summary["reason"]
    feet = stance_feet(result.log)
    on_box = feet[:, 2] == 0.3
    assert on_box.sum() >= 3  # ran across the box
    first, last = np.flatnonzero(on_box)[[0, -1]]
    assert not on_box[:first].any() and not on_box[last + 1:].any() and last + 3 < len(feet)
    for foot in feet:  # every foot on the ground under it, 2 cm from the box's rim
        assert foot[2] == pytest.approx(scenario.terrain.height(foot[0], foot[1]), abs=1e-9)
        assert abs(box.signed_distance(foot[0], foot[1])) >= 0.02
    speed = result.log["com_vel"][touchdowns(result.log)[-3:], 0]
    assert np.all(np.abs(speed - 1.0) < 0.05)  # back at the joystick speed after the jump down


def test_flat_terrain_equals_no_terrain():
    base = load_scenario("fig7_accelerate").with_overrides(duration=4.0)
    flat = base.with_overrides(terrain=terrain_from_table({"kind": "flat"}))
    a = simulate("paper", base, OPTIONS).log
    b = simulate("paper", flat, OPTIONS).log
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key]), key


@pytest.mark.parametrize("dz", [0.05, -0.05])
def test_floor_fault_feet_land_on_the_changed_floor(dz):
    scenario = load_scenario("fig7_accelerate").with_overrides(duration=6.0)
    result = simulate("paper", scenario, RunOptions(tracker="projection",
                                                    faults=Faults(floor_height=dz, floor_step=5)))
    assert result.summary["status"] == "ok", result.summary["reason"]  # survives
    heights = stance_feet(result.log)[:, 2]
    assert np.all(heights[:4] == 0.0)
    assert np.allclose(heights[4:], dz, atol=1e-12) and len(heights) > 10


def test_floor_fault_zero_is_no_fault():
    options = RunOptions(tracker="projection", faults=Faults(floor_height=0.0, floor_step=3))
    scenario = load_scenario("fig7_accelerate").with_overrides(duration=1.0)
    a = simulate("paper", scenario, OPTIONS).log
    b = simulate("paper", scenario, options).log
    assert all(np.array_equal(a[key], b[key]) for key in a)


def test_floor_fault_with_other_faults():
    """The floor change combines with the other faults: with a 10 % heavier plant the feet
    still land on the changed floor, and the heavier plant hops lower than the nominal one."""
    scenario = load_scenario("fig7_accelerate").with_overrides(duration=3.0)
    floor = Faults(floor_height=0.05, floor_step=2)
    light = simulate("paper", scenario, RunOptions(tracker="projection", faults=floor))
    heavy = simulate("paper", scenario, RunOptions(
        tracker="projection", faults=Faults(floor_height=0.05, floor_step=2, mass_error=10.0)))
    for result in (light, heavy):
        heights = stance_feet(result.log)[:, 2]
        assert heights[0] == 0.0 and np.allclose(heights[1:], 0.05, atol=1e-12)
    assert heavy.log["com_pos"][:, 2].max() < light.log["com_pos"][:, 2].max() - 0.01


@pytest.mark.parametrize("table, field", [
    ({"kind": "hills"}, "terrain.kind"),
    ({"kind": "steps"}, "terrain.steps"),
    ({"kind": "steps", "steps": [[1.0, 0.5, 0.1]]}, "terrain.steps[0]"),
    ({"kind": "steps", "steps": [[0.0, 1.0]]}, "terrain.steps[0]"),
    ({"kind": "steps", "steps": [[0.0, 1.0, 0.1], [0.5, 2.0, 0.2]]}, "terrain.steps"),
    ({"kind": "steps", "steps": [[0.0, 1.0, "x"]]}, "terrain.steps[0]"),
    ({"kind": "steps", "steps": [[0.0, 1.0, 0.1]], "height": 1.0}, "terrain.height"),
    ({"kind": "flat", "margin": -0.1}, "terrain.margin"),
    ({"kind": "stones"}, "terrain.stone"),
    ({"kind": "stones", "stone": [{"centre": [0, 0], "height": 0.0}]}, "terrain.stone[0].radius"),
    ({"kind": "stones", "stone": [{"centre": [0, 0], "height": 0.0, "radius": -1}]},
     "terrain.stone[0].radius"),
    ({"kind": "stones", "stone": [{"centre": [0], "height": 0.0, "radius": 0.1}]},
     "terrain.stone[0].centre"),
    ({"kind": "stones", "stone": [{"centre": [0, 0], "height": -2.0, "radius": 0.1}]},
     "terrain.gap_depth"),
    ({"kind": "stones", "random": {"count": 1}}, "terrain.random.count"),
    ({"kind": "stones", "random": {"spacing": [0.9, 0.5]}}, "terrain.random.spacing"),
    ({"kind": "stones", "random": {"colour": 1}}, "terrain.random.colour"),
    ({"kind": "stones", "random": {"radius": 0.1, "size": [0.3, 0.2]}}, "terrain.random.size"),
    ({"kind": "stones", "random": {"spacing": [0.5, 0.9], "gap": [0.1, 0.2]}},
     "terrain.random.gap"),
    ({"kind": "stones", "random": {"gap": [-0.1, 0.2]}}, "terrain.random.gap"),
    ({"kind": "stones", "random": {"size": [0.3, 0.0]}}, "terrain.random.size"),
    ({"kind": "boxes"}, "terrain.box"),
    ({"kind": "boxes", "box": [{"centre": [0, 0], "height": 0.3}]}, "terrain.box[0].size"),
    ({"kind": "boxes", "box": [{"centre": [0, 0], "height": 0.3, "size": [1, 0]}]},
     "terrain.box[0].size"),
])
def test_bad_terrain_tables_name_the_field(table, field):
    with pytest.raises(ConfigError) as info:
        scenario_from_dict({"duration": 1.0, "terrain": table}, "bad.toml")
    assert info.value.field == field
    assert "bad.toml" in str(info.value)


def test_mujoco_model_has_the_terrain():
    from bid_wbc.robot import load_robot
    from bid_wbc.sim.mujoco_model import build_mujoco_model

    robot = load_robot("biped3d")
    flat, _ = build_mujoco_model(robot, 0.001)
    for name, solids in (("stairs_up_down", 19), ("stepping_stones", 30), ("box_jump", 1)):
        scenario = load_scenario(name)
        model, _ = build_mujoco_model(robot, 0.001, scenario.terrain)
        assert model.ngeom == flat.ngeom + solids
    box = model.geom("terrain_0")
    assert box.pos[2] + box.size[2] == pytest.approx(0.3)  # the box's top
    assert np.allclose(box.size[:2], (1.0, 0.5))


def test_terrain_geometry():
    terrain = terrain_from_table({"kind": "steps", "steps": [[1.0, 2.0, 0.1]], "margin": 0.05})
    assert terrain.height(0.5, 0.0) == 0.0 and terrain.height(1.5, 3.0) == 0.1
    assert terrain.foothold(0.98, 0.0) == (0.95, 0.0, 0.0)
    assert terrain.foothold(1.01, 0.0) == (1.05, 0.0, 0.1)
    assert terrain.foothold(0.98, 0.0, prefer=0.1) == (1.05, 0.0, 0.1)
    boxes = terrain_from_table({"kind": "boxes",
                                "box": [{"centre": [0, 0], "size": [2, 1], "height": 0.3}]})
    assert boxes.height(0.9, 0.4) == 0.3 and boxes.height(1.1, 0.0) == 0.0
    assert boxes.foothold(0.98, 0.0) == pytest.approx((0.95, 0.0, 0.3))
    assert boxes.foothold(1.02, 0.0) == pytest.approx((1.05, 0.0, 0.0))
    stones = terrain_from_table({"kind": "stones", "stone": [
        {"centre": [0, 0], "radius": 0.1, "height": 0.05},
        {"centre": [1, 0], "size": [0.2, 0.4], "height": -0.05}]})
    assert stones.height(0.5, 0.0) == stones.floor == -1.0
    assert stones.foothold(0.3, 0.0) == pytest.approx((0.05, 0.0, 0.05))
    assert stones.foothold(0.8, 0.5) == pytest.approx((0.95, 0.15, -0.05))
    assert stones.offset(0.1).height(0.0, 0.0) == pytest.approx(0.15)


def test_a_foot_on_each_step_in_turn():
    """``Terrain.foothold(..., ahead, prior)`` on steps: in an edge band the side ahead,
    unless the step behind is one the prior foot has not stood on (then that step: no step
    skipped); the same running down (the travel along -x)."""
    steps = terrain_from_table({"kind": "steps", "margin": 0.1,
                                "steps": [[1.0, 1.6, 0.1], [1.6, 2.2, 0.2], [2.2, 2.8, 0.3]]})
    forward, backward = (1.0, 0.0), (-1.0, 0.0)
    cases = [  # (x, travel, prior foot, foothold)
        (1.55, forward, None, (1.7, 0.0, 0.2)),
        (1.55, forward, (0.8, 0.0), (1.5, 0.0, 0.1)),    # prior on the floor: the first step
        (1.55, forward, (1.2, 0.0), (1.7, 0.0, 0.2)),    # prior on the first: on to the second
        (1.62, backward, (2.5, 0.0), (1.7, 0.0, 0.2)),   # down from the third: the second
        (1.62, backward, (1.9, 0.0), (1.5, 0.0, 0.1)),   # prior on the second: the first
        (1.9, forward, (0.0, 0.0), (1.9, 0.0, 0.2)),     # outside every band: the point itself
    ]
    for x, travel, prior, expected in cases:
        assert steps.foothold(x, 0.0, ahead=travel, prior=prior) == pytest.approx(expected)


def test_a_foot_short_of_a_box_stays_on_the_floor():
    """At a box's rim with ``ahead`` and ``prior``: the nearer side when it lies ahead of the
    prior foot, else the side ahead."""
    boxes = terrain_from_table({"kind": "boxes", "margin": 0.15,
                                "box": [{"centre": [3.5, 0.0], "size": [1.0, 1.0], "height": 0.3}]})
    forward = (1.0, 0.0)
    cases = [  # (x, prior foot, foothold)
        (2.95, None, (3.15, 0.0, 0.3)),
        (2.95, (2.5, 0.0), (2.85, 0.0, 0.0)),   # the floor side lies ahead of the prior foot
        (2.95, (2.9, 0.0), (3.15, 0.0, 0.3)),   # it would lie behind it: onto the box
        (3.05, (2.5, 0.0), (3.15, 0.0, 0.3)),   # on the box side of the rim already
    ]
    for x, prior, expected in cases:
        assert boxes.foothold(x, 0.0, ahead=forward, prior=prior) == pytest.approx(expected)


def test_a_sole_lifted_next_to_a_rim_rises_before_it_moves():
    """``swing_shape``: a swing from the floor 0.17 m before a 0.3 m box onto it would need a
    lift of most of a metre with the paper's spline (the rim is crossed early, where l(s) is
    small); the later start of the horizontal blend lowers it, and the sole still clears the
    ground under its path (checked on a fine grid of s, independently of the samples the lift
    was found on).  On level ground: the paper's spline."""
    from bid_wbc.template.clearance import swing_lift, swing_shape
    from bid_wbc.template.swing import swing_position

    box = terrain_from_table({"kind": "boxes", "margin": 0.05,
                              "box": [{"centre": [4.0, 0.0], "size": [2.0, 1.0], "height": 0.3}]})
    lift, target, radius, height = np.array([2.83, 0.0, 0.0]), np.array([3.7, 0.0, 0.3]), 0.108, 0.12
    paper = swing_lift(box, lift, target, height, radius)
    h, window, bump, _ = swing_shape(box, lift, target, height, radius)
    assert bump == 0.0  # no obstacle
    assert paper > 0.6 and window[0] > 0.0 and h < paper - 0.2
    for s in np.linspace(0.02, 0.98, 400):
        x, y, z = swing_values(lift, target, 0.0, 1.0, s, h, 0.0, window)[0]
        rim = [box.height(x + radius * np.cos(a), y + radius * np.sin(a))
               for a in np.linspace(0.0, 2.0 * np.pi, 16)]
        l = 16.0 * s * s * (1.0 - s) ** 2
        # between the lift's 24 samples of s the clearance may be short of swing_height l(s):
        # at least half of it is kept (clearance.TOLERANCE below the ground allowed)
        assert z >= max(rim) + 0.5 * height * l - 0.011, (s, z, max(rim))
    flat = terrain_from_table({"kind": "steps", "steps": [[10.0, 11.0, 0.1]]})
    assert swing_shape(flat, lift, np.array([3.4, 0.0, 0.0]), height, radius) == \
        (height, (0.0, 1.0), 0.0, 0.5)
    np.testing.assert_array_equal(
        swing_position(lift, target, 0.0, 1.0, 0.4, h),
        swing_values(lift, target, 0.0, 1.0, 0.4, h, 0.0, (0.0, 1.0))[0])


def _stance_inputs():
    from bid_wbc.config import load_controller
    from bid_wbc.template import CmpNodes

    params = load_controller("paper").template
    nodes = CmpNodes(params.stance_time, params.cmp_nodes)
    pos, vel = np.array([0.1, 0.05, 1.0]), np.array([1.2, -0.1, -1.4])

    def target(t_td, leg):
        return np.array([0.1 + 1.5 * t_td, 0.06])
    return params, nodes, pos, vel, target


def test_stance_on_level_ground_equals_the_flat_plan():
    from bid_wbc.template import plan_stance
    from bid_wbc.template.stance import StanceGround

    params, nodes, pos, vel, target = _stance_inputs()
    flat = plan_stance(params, nodes, 0, 0.0, pos, vel, target)
    level = plan_stance(params, nodes, 0, 0.0, pos, vel, target, StanceGround(0.0, 0.0))
    assert flat.ground is None and level.ground == (0.0, 0.0, None, -np.inf)
    for a, b in zip(flat[:-1], level[:-1]):
        assert np.array_equal(a, b)


def test_foothold_puts_the_mean_cmp_on_it():
    """(18) solved for chi_TD,2,des so that the mean CMP (22) lands on the foothold."""
    from bid_wbc.template import cmp_trajectory, plan_stance
    from bid_wbc.template.stance import StanceGround

    params, nodes, pos, vel, target = _stance_inputs()
    free = plan_stance(params, nodes, 0, 0.0, pos, vel, target, StanceGround(0.1, 0.2))
    goal = (float(free.foot[0]) + 0.07, float(free.foot[1]) - 0.04)
    moved = plan_stance(params, nodes, 0, 0.0, pos, vel, target, StanceGround(0.1, 0.2),
                        lambda cmp: goal)
    assert np.allclose(moved.foot, (*goal, 0.1), atol=1e-9)
    # the mean of the CMP trajectory (21) over the stance, on the stance's ground plane
    times = np.linspace(0.0, params.stance_time, 20001)
    cmp = cmp_trajectory(moved.coeffs, times, params.stance_time, 0.1)
    assert np.allclose(np.trapezoid(cmp, times, axis=0) / params.stance_time, goal, atol=1e-6)
    # the apex of the plan is Delta z_apex,des above the higher ground
    z_to, zdot_to = moved.takeoff_pos[2], moved.takeoff_vel[2]
    assert z_to + zdot_to**2 / (2 * params.gravity) == pytest.approx(0.2 + APEX, abs=1e-9)


def test_a_sole_on_a_rectangular_stone_keeps_every_contact_point_inside():
    """biped3d's sole (contact points at +-0.10 m along and +-0.04 m across the foot) on a
    0.30 x 0.20 m stone with a 2 cm margin: the footholds of points all over and around the
    stone put each of the four contact points (the foot turned to the path, +x) at least 3 cm
    inside the stone's edges (the margin and 1 cm for the foot's landing error), computed here
    from the points; and they use the room there is, +-2 cm along and +-3 cm across (a disc of
    the sole's radius would leave +-2.2 cm and none even without the 1 cm)."""
    from bid_wbc.robot import load_robot
    from bid_wbc.template.sole import Sole

    points = load_robot("biped3d").contact_points
    sole = Sole.of_points(points)
    assert sole.half == pytest.approx((0.10, 0.04)) and sole.radius == pytest.approx(0.1077, abs=1e-4)
    stone = {"centre": [1.0, 0.2], "size": [0.30, 0.20], "height": 0.05}
    terrain = sole.footholds(terrain_from_table({"kind": "stones", "margin": 0.02,
                                                 "stone": [stone]}))
    reached = []
    for x in np.linspace(0.7, 1.3, 25):
        for y in np.linspace(-0.1, 0.5, 25):
            fx, fy, fz = terrain.foothold(x, y)
            assert fz == 0.05
            for px, py, _ in points[0]:
                inside = min(0.15 - abs(fx + px - 1.0), 0.10 - abs(fy + py - 0.2))
                assert inside >= 0.03 - 1e-9, (x, y, fx, fy)
            reached.append((fx, fy))
    reached = np.array(reached)
    assert reached[:, 0].min() == pytest.approx(0.98) and reached[:, 0].max() == pytest.approx(1.02)
    assert reached[:, 1].min() == pytest.approx(0.17) and reached[:, 1].max() == pytest.approx(0.23)


def test_a_long_stone_is_run_up_on_and_the_stones_are_taken_in_turn():
    """On stepping_stones_sole.toml's start platform the runner runs up while the first stone
    is more than 1.5 strides ahead and another stride fits on the platform; on a stone the size
    of the sole it never does.  A stance previewed after a foot on stone i is planned on stone
    i + 1, even where the CoM half a stance after its touch-down is nearer stone i."""
    from bid_wbc.config import load_controller
    from bid_wbc.template import CmpNodes
    from bid_wbc.template.stones import plan_on_stones, running_up, stride_length

    params = load_controller("paper").template
    terrain = load_scenario("stepping_stones_sole").terrain
    platform, first, second = terrain.patches[:3]
    stride = stride_length(params, 1.2)
    assert stride == pytest.approx(1.2 * (0.15 + 2 * np.sqrt(2 * 0.1 / 9.81)))
    vel = np.array([1.2, 0.0, -1.4])

    def at(x):  # a touch-down whose foot estimate (half a stance later) is at x
        return np.array([x - 0.5 * params.stance_time * 1.2, 0.0, 1.0])
    assert running_up(params, terrain, at(0.0), vel, 0.0)  # standing: every stride fits
    assert running_up(params, terrain, at(first.centre[0] - 1.6 * stride), vel, 1.2)
    assert not running_up(params, terrain, at(first.centre[0] - 1.4 * stride), vel, 1.2)
    assert not running_up(params, terrain, at(first.centre[0]), vel, 1.2)  # a small stone
    nodes = CmpNodes(params.stance_time, params.cmp_nodes)
    near_first = at(first.centre[0] + 0.6 * (second.centre[0] - first.centre[0]) * 0.5)
    plan = plan_on_stones(params, nodes, terrain, 0, 0.0, near_first, vel, 1.2,
                          prior=(float(first.centre[0]), float(first.centre[1])))
    def stone_of(plan):
        inside = [patch.signed_distance(float(plan.foot[0]), float(plan.foot[1]))
                  for patch in terrain.patches]
        assert min(inside) < 0.0
        return int(np.argmin(inside))
    assert stone_of(plan) == 2
    assert stone_of(plan_on_stones(params, nodes, terrain, 0, 0.0, near_first, vel, 1.2)) == 1


def test_planner_on_terrain_needs_sensed_contact():
    from bid_wbc.config import load_controller
    from bid_wbc.template import BidPlanner, Joystick

    params = load_controller("paper").template
    planner = BidPlanner(params, 0.001, Joystick(), terrain=terrain_from_table({"kind": "flat"}))
    with pytest.raises(ConfigError) as info:
        planner.step(0.0, np.array([0.0, 0.0, 1.1]), np.zeros(3))
    assert info.value.field == "terrain"


def test_a_terrain_log_carries_its_terrain(tmp_path):
    from bid_wbc.log import load_log, save_log
    from bid_wbc.viz.logio import check_log, log_terrain
    from bid_wbc.viz.recording import record

    scenario = load_scenario("stepping_stones").with_overrides(duration=0.3)
    assert terrain_from_table(scenario.terrain.to_table()) == scenario.terrain
    log = simulate("paper", scenario, OPTIONS).log
    save_log(log, tmp_path / "log.npz")
    loaded = load_log(tmp_path / "log.npz")
    assert log_terrain(loaded) == scenario.terrain
    vis, scene, _ = record(loaded, 50.0, fps=10.0)
    assert scene.terrain == scenario.terrain
    paths = {c.get("path") for c in vis.window.scene_commands()}
    assert "/meshcat/bid/terrain/0029" in paths  # 30 stones drawn
    loaded["terrain"] = np.array("{not json")
    with pytest.raises(Exception) as info:
        check_log(loaded)
    assert "terrain" in str(info.value)
    assert "terrain" not in simulate("paper", scenario.with_overrides(terrain=None), OPTIONS).log
