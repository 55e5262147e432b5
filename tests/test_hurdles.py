"""Obstacles (``[[terrain.box]]`` with ``foothold = false``): jumped over, never stepped on.

The checks read the log's raw fields (``foot_pos``, ``com_pos``, ``stance_leg``) against the
scenario file's boxes, measured here from their centres and sizes, not through the terrain's own
methods; the swing lift is checked on the spline itself, sampled densely.
"""
from __future__ import annotations

import numpy as np
import pytest

from bid_wbc.errors import ConfigError
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import load_scenario, scenario_from_dict
from bid_wbc.template.clearance import obstacle_lift
from bid_wbc.template.swing import swing_position
from bid_wbc.terrain import terrain_from_table

APEX = 1.1          # Delta z_apex,des of controllers/paper.toml [m]
SWING_HEIGHT = 0.15  # swing_height of controllers/paper.toml [m]


def hurdle_boxes(scenario) -> list[tuple[float, float, float, float, float]]:
    """(cx, cy, half_x, half_y, top) of each obstacle, from the scenario's terrain table."""
    out = []
    for box in scenario.terrain.to_table()["box"]:
        assert box.get("foothold") is False
        (cx, cy), (lx, ly) = box["centre"], box["size"]
        out.append((cx, cy, 0.5 * lx, 0.5 * ly, box["height"]))
    return out


def outside(x, y, box) -> np.ndarray:
    """Distance [m] of the points (x, y) outside a box's footprint (negative inside)."""
    cx, cy, hx, hy, _ = box
    qx, qy = np.abs(np.asarray(x) - cx) - hx, np.abs(np.asarray(y) - cy) - hy
    return np.where((qx > 0) | (qy > 0), np.hypot(np.maximum(qx, 0), np.maximum(qy, 0)),
                    np.maximum(qx, qy))


@pytest.fixture(scope="module")
def hurdles():
    scenario = load_scenario("hurdles")
    return scenario, simulate("paper", scenario, RunOptions(tracker="projection"))


def test_the_point_mass_runs_over_the_hurdles_and_no_foot_touches_one(hurdles):
    scenario, result = hurdles
    assert result.summary["status"] == "ok", result.summary["reason"]
    log = result.log
    boxes = hurdle_boxes(scenario)
    assert len(boxes) == 3 and all(b[4] == 0.2 and 2 * b[2] == 0.15 for b in boxes)
    feet, leg = log["foot_pos"], log["stance_leg"]
    over = 0
    for box in boxes:
        for foot in (0, 1):
            x, y, z = feet[:, foot, 0], feet[:, foot, 1], feet[:, foot, 2]
            above = outside(x, y, box) <= 0.0
            over += above.sum()
            if above.any():  # a swing foot over the hurdle clears its top
                assert (z[above] - box[4]).min() >= 0.02, (box, (z[above] - box[4]).min())
        stance = leg >= 0
        standing = feet[np.flatnonzero(stance), leg[stance]]
        # every stance foot the terrain's margin (5 cm) from the hurdle
        assert outside(standing[:, 0], standing[:, 1], box).min() >= 0.05 - 1e-9
    assert over > 100  # the feet did pass over the hurdles
    assert feet[-1, :, 0].min() > boxes[-1][0] + 1.0  # past the last one


def test_the_flight_that_crosses_a_hurdle_has_its_apex_above_the_top(hurdles):
    scenario, result = hurdles
    log = result.log
    leg, z, feet = log["stance_leg"], log["com_pos"][:, 2], log["foot_pos"]
    starts = np.flatnonzero((leg[1:] >= 0) & (leg[:-1] < 0)) + 1
    crossed = []
    for box in hurdle_boxes(scenario):
        for a, b in zip(starts, starts[1:]):
            x_from, x_to = feet[a, leg[a], 0], feet[b, leg[b], 0]
            if x_from < box[0] < x_to:  # the flight between these stances carries the feet over
                flight = np.flatnonzero(leg[a:b] < 0) + a
                crossed.append(z[flight].max())
                assert z[flight].max() == pytest.approx(box[4] + APEX, abs=5e-3)
    assert len(crossed) == 3
    # the other flights keep the floor's apex
    apexes = [z[np.flatnonzero(leg[a:b] < 0) + a].max() for a, b in zip(starts[3:], starts[4:])]
    assert min(apexes) == pytest.approx(APEX, abs=5e-3)


def test_the_swing_lift_clears_an_obstacle_at_its_faces():
    """Lifting off 5 cm before a 0.2 m hurdle to land 1.2 m further: the spline with the lift
    of :func:`obstacle_lift` is above the top wherever it is over the hurdle (sampled at
    20,001 points), and the one with only the flat floor's lift is not."""
    terrain = terrain_from_table({"kind": "boxes", "box": [
        {"centre": [0.5, 0.0], "size": [0.15, 1.2], "height": 0.2, "foothold": False}]})
    lift_pos, target = np.array([0.375, 0.0, 0.0]), np.array([1.575, 0.0, 0.0])
    need = obstacle_lift(terrain.obstacles, lift_pos, target, 0.0)
    s = np.linspace(0.0, 1.0, 20001)

    def lowest_over(h):
        points = np.array([swing_position(lift_pos, target, 0.0, 1.0, t, h) for t in s])
        over = np.abs(points[:, 0] - 0.5) <= 0.075
        return (points[over, 2] - 0.2).min()

    assert lowest_over(SWING_HEIGHT + need) > 0.0
    assert lowest_over(SWING_HEIGHT) < 0.0


def test_an_obstacle_is_never_a_foothold():
    terrain = terrain_from_table({"kind": "boxes", "margin": 0.05, "box": [
        {"centre": [1.0, 0.0], "size": [0.2, 1.0], "height": 0.2, "foothold": False}]})
    assert terrain.height(1.0, 0.0) == 0.2  # ground for the plant and the swing
    assert terrain.foothold(1.05, 0.0) == pytest.approx((1.15, 0.0, 0.0))  # nearest side
    assert terrain.foothold(0.97, 0.0) == pytest.approx((0.85, 0.0, 0.0))
    # with the travel's direction: over it, to the side the travel leaves it by
    assert terrain.foothold(0.88, 0.0, ahead=(1.0, 0.0)) == pytest.approx((1.15, 0.0, 0.0))
    assert terrain.foothold(1.12, 0.0, ahead=(1.0, 0.0)) == pytest.approx((1.15, 0.0, 0.0))
    assert terrain.foothold(0.5, 0.0) == (0.5, 0.0, 0.0)  # away from it: unchanged
    assert terrain.obstacle_top((0.5, 0.0), (1.5, 0.0)) == 0.2
    assert terrain.obstacle_top((0.5, 0.0), (0.85, 0.0)) == -np.inf
    assert terrain.obstacle_top((1.0, 0.8), (2.0, 0.8)) == -np.inf  # beside it
    table = terrain.to_table()
    assert table["box"][0]["foothold"] is False
    assert terrain_from_table(table) == terrain
    assert not terrain.offset(0.1).patches[0].foothold


def test_a_foothold_that_is_not_a_boolean_names_the_field():
    with pytest.raises(ConfigError) as info:
        scenario_from_dict({"duration": 1.0, "terrain": {"kind": "boxes", "box": [
            {"centre": [0, 0], "size": [1, 1], "height": 0.2, "foothold": "no"}]}}, "bad.toml")
    assert info.value.field == "terrain.box[0].foothold"
    assert "bad.toml" in str(info.value)


def test_the_mujoco_model_has_the_hurdles():
    from bid_wbc.robot import load_robot
    from bid_wbc.sim.mujoco_model import build_mujoco_model

    robot = load_robot("biped3d")
    flat, _ = build_mujoco_model(robot, 0.001)
    model, _ = build_mujoco_model(robot, 0.001, load_scenario("hurdles").terrain)
    assert model.ngeom == flat.ngeom + 3
    hurdle = model.geom("terrain_0")
    assert hurdle.pos[2] + hurdle.size[2] == pytest.approx(0.2)
    assert np.allclose(hurdle.size[:2], (0.075, 0.6))
