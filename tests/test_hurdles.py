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
from bid_wbc.template.clearance import OBSTACLE_CLEARANCE, obstacle_swing_shape
from bid_wbc.template.swing import lift_profile, swing_values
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
    """Lifting off 5 cm before a 0.2 m hurdle to land 1.2 m further: the spline with the bump
    of :func:`obstacle_swing_shape` is above the top wherever it is over the hurdle (sampled at
    20,001 points), and the one with only the flat floor's lift is not."""
    terrain = terrain_from_table({"kind": "boxes", "box": [
        {"centre": [0.5, 0.0], "size": [0.15, 1.2], "height": 0.2, "foothold": False}]})
    lift_pos, target = np.array([0.375, 0.0, 0.0]), np.array([1.575, 0.0, 0.0])
    h, window, bump, peak = obstacle_swing_shape(terrain, lift_pos, target, SWING_HEIGHT, 0.0)
    s = np.linspace(0.0, 1.0, 20001)

    def lowest_over(e):
        points = np.array([swing_values(lift_pos.tolist(), target.tolist(), 0.0, 1.0, t, h,
                                        0.0, window, e, peak)[0] for t in s])
        over = np.abs(points[:, 0] - 0.5) <= 0.075
        return (points[over, 2] - 0.2).min()

    assert lowest_over(bump) > 0.0
    assert lowest_over(0.0) < 0.0


def test_the_bump_peaks_at_its_peak_and_its_derivatives_are_its_slopes():
    """l_p(s) = s^a (1 - s)^b / (s_p^a (1 - s_p)^b): 1 at s_p and less elsewhere, 0 with zero
    slope at both ends, 16 s^2 (1 - s)^2 for s_p = 1/2; its first and second derivatives
    against central differences of its values."""
    s = np.linspace(0.0, 1.0, 2001)
    for peak in (0.3, 0.5, 0.62, 0.75):
        values = np.array([lift_profile(t, peak)[0] for t in s])
        assert values.max() == pytest.approx(1.0, abs=1e-6)
        assert s[np.argmax(values)] == pytest.approx(peak, abs=1e-3)
        assert values[0] == values[-1] == 0.0
        assert lift_profile(1e-4, peak)[0] < 1e-6 and lift_profile(1.0 - 1e-4, peak)[0] < 1e-6
        h = 1e-5
        for t in (0.1, 0.4, 0.7, 0.9):
            value, slope, curvature = lift_profile(t, peak)
            up, down = lift_profile(t + h, peak)[0], lift_profile(t - h, peak)[0]
            assert slope == pytest.approx((up - down) / (2 * h), rel=1e-6, abs=1e-9)
            assert curvature == pytest.approx((up - 2 * value + down) / h ** 2, rel=1e-4, abs=1e-4)
    quartic = 16.0 * s ** 2 * (1.0 - s) ** 2
    assert np.allclose([lift_profile(t, 0.5)[0] for t in s], quartic, atol=1e-12)


def test_a_leading_foot_clears_a_hurdle_near_the_end_of_its_path():
    """The leading foot of biped3d's crossing: from 1.3 m before a 0.2 m hurdle's near face to
    0.158 m past its far face (the hurdle at 83-94 % of the path).  The bump peaks while the
    foot is over the hurdle; the sole (a 0.108 m disc, 24 points on its rim) clears the top by
    at least OBSTACLE_CLEARANCE at the faces, sampled at 4,001 points with the spline's own
    velocities checked against differences of its positions, and the highest point of the
    swing is far below the 0.6-0.9 m the symmetric quartic needed."""
    radius, swing = 0.108, 0.12
    terrain = terrain_from_table({"kind": "boxes", "box": [
        {"centre": [3.5, 0.0], "size": [0.15, 1.2], "height": 0.2, "foothold": False}]})
    lift_pos, target = np.array([2.17, 0.0, 0.0]), np.array([3.733, 0.0, 0.0])
    h, window, bump, peak = obstacle_swing_shape(terrain, lift_pos, target, swing, radius)
    assert h == swing and window == (0.0, 1.0) and bump > 0.0 and 0.5 < peak <= 0.75
    s = np.linspace(0.0, 1.0, 4001)
    points = np.array([swing_values(lift_pos.tolist(), target.tolist(), 0.0, 1.0, t, h, 0.0,
                                    window, bump, peak)[0] for t in s])
    rim = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
    lowest = np.inf
    for (x, y, z) in points:
        xs, ys = x + radius * np.cos(rim), y + radius * np.sin(rim)
        if (np.abs(xs - 3.5) <= 0.075).any():
            lowest = min(lowest, z - 0.2)
    assert lowest >= OBSTACLE_CLEARANCE - 0.005, lowest
    assert points[:, 2].max() < 0.5
    k = 1500
    velocity = swing_values(lift_pos.tolist(), target.tolist(), 0.0, 1.0, s[k], h, 0.0, window,
                            bump, peak)[1]
    assert velocity[2] == pytest.approx((points[k + 1, 2] - points[k - 1, 2])
                                        / (s[k + 1] - s[k - 1]), rel=1e-4)
    # a swing that crosses no obstacle has no bump
    assert obstacle_swing_shape(terrain, lift_pos, np.array([3.2, 0.0, 0.0]), swing,
                                radius) is None


def test_a_foothold_short_of_an_obstacle_may_stay_short_of_it():
    """With the travel's direction and the foot before it: a point nearer the obstacle's near
    side moves back across it when that still lies ahead of the prior foot; else over it."""
    terrain = terrain_from_table({"kind": "boxes", "margin": 0.05, "box": [
        {"centre": [1.0, 0.0], "size": [0.2, 1.0], "height": 0.2, "foothold": False}]})
    forward = (1.0, 0.0)
    assert terrain.foothold(0.88, 0.0, ahead=forward, prior=(0.3, 0.0)) == \
        pytest.approx((0.85, 0.0, 0.0))
    assert terrain.foothold(1.12, 0.0, ahead=forward, prior=(0.3, 0.0)) == \
        pytest.approx((1.15, 0.0, 0.0))
    assert terrain.foothold(0.88, 0.0, ahead=forward, prior=(0.86, 0.0)) == \
        pytest.approx((1.15, 0.0, 0.0))  # back would not be ahead of the prior foot
    wider = terrain.with_margin(0.05, 0.08)  # obstacle_margin
    assert wider.foothold(1.12, 0.0, ahead=forward, prior=(0.3, 0.0)) == \
        pytest.approx((1.18, 0.0, 0.0))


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
