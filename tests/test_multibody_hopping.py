"""Hopping in place with the 50 kg URDF biped in MuJoCo: template -> whole-body QP -> torques.

Every number is measured from the log's raw fields (MuJoCo's state mapped to Pinocchio's q, v,
the simulator's contact flags and ground forces), independently of the controller: apexes from
the ballistic flight (z + zdot^2 / 2 g at the first rising tick of a flight), the torso's tilt
from the base quaternion, slip from the sole frame's travel while its contact flag holds,
torques against the URDF's effort limits read by Pinocchio itself.
"""
from __future__ import annotations

import functools

import numpy as np

from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario
from bid_wbc.sim import ForceWindow

import mb_measure as mb
from mb_measure import G, apexes, segments, slips, tilt_deg

DESIGN_APEX = 1.1  # controllers/biped3d.toml: z_floor + apex_height [m]


@functools.lru_cache(maxsize=None)
def hop(robot: str = "biped3d", gait: str = "two_feet", duration: float = 5.0,
        push: tuple | None = None):
    pushes = (ForceWindow(*push),) if push else ()
    scenario = Scenario(duration=duration, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                        pushes=pushes, name="hop")
    controller = "biped3d_hop" if gait == "two_feet" else "biped3d"
    return simulate(controller, scenario, RunOptions(robot=robot))


def assert_hops_within_limits(log, robot: str, mu: float = 0.55, measured: bool = True):
    mb.assert_no_fallback_and_torques_within_limits(log, robot)
    # the QP's planned ground force on each foot: inside its pyramid on every tick (each corner
    # is, so their sum is)
    planned = log["foot_force_qp"]
    slack = 1e-6 * 50.0 * G
    assert np.all(planned[..., 2] >= -slack)
    assert np.all(np.abs(planned[..., :2]) <= mu * planned[..., 2:] + slack), "planned force"
    if not measured:
        return
    # MuJoCo's ground force: inside the same pyramid (to the 5 % + 5 N by which the plant's force
    # may differ from the planned one where the plan sits on the pyramid's edge) except within 5 ms
    # of a contact's or a stance's start or end (the impact and the lift-off, where the plant's
    # contact is made or broken) and below 5 % of the body weight; the plant's own cone is
    # wider (mu 0.8)
    force = log["foot_force"]
    normal = force[..., 2]
    assert np.all(normal >= -1e-6)
    contact = log["foot_contact"].astype(bool)
    edge = np.zeros_like(contact)
    edge[1:] = contact[1:] != contact[:-1]
    edge[1:] |= (log["phase"][1:] != log["phase"][:-1])[:, None]
    transition = edge.copy()
    for shift in range(1, 6):
        transition[shift:] |= edge[:-shift]
        transition[:-shift] |= edge[shift:]
    light = normal < 0.05 * 50.0 * G
    inside = np.all(np.abs(force[..., :2]) <= 1.05 * mu * normal[..., None] + 5.0, axis=-1)
    assert np.all(inside | transition | light), "a measured foot force outside the pyramid"


# ----------------------------------------------------------------- two-foot hopping, biped3d
def test_two_foot_hopping_in_place_meets_the_template():
    result = hop()
    log = result.log
    assert result.summary["status"] == "ok", result.summary["reason"]
    heights = apexes(log)
    assert len(heights) >= 10, heights
    assert np.all(np.abs(heights[2:] - DESIGN_APEX) < 0.01), heights  # from the 3rd hop
    assert max(slips(log)) < 0.005
    assert tilt_deg(log).max() < 5.0
    assert np.abs(log["com_pos"][:, :2]).max() < 0.10  # horizontal drift
    assert_hops_within_limits(log, "biped3d")


def test_measured_com_force_is_the_planned_one():
    """In stance the ground force MuJoCo applies is the template's leg force (28): the QP's
    linear-momentum task holds, checked against the simulator's own contact forces."""
    log = hop().log
    errors = []
    for a, b in segments(log["phase"], 1)[2:]:
        desired = log["f_leg_des"][a + 5:b - 5]
        measured = log["foot_force"][a + 5:b - 5].sum(axis=1)
        rms = np.sqrt(np.mean(np.sum((measured - desired) ** 2, axis=1)))
        errors.append(rms / np.linalg.norm(desired, axis=1).max())
    assert np.median(errors) < 0.05, errors


def test_a_lateral_push_in_the_fifth_hop_is_rejected():
    # the 5th flight starts at about 1.9 s (0.44 s a hop after a 0.14 s drop)
    result = hop(push=((0.0, 50.0, 0.0), 1.90, 2.20))
    log = result.log
    assert result.summary["status"] == "ok", result.summary["reason"]
    pushed = log["f_ext"][:, 1] > 0
    assert pushed.sum() == 300
    after = log["t"] > log["t"][pushed][-1] + 2.0
    assert np.abs(log["com_pos"][after, :2]).max() < 0.10  # back within 10 cm
    assert_hops_within_limits(log, "biped3d")


# ----------------------------------------------------------------- alternating hops
def test_alternating_single_leg_hops_in_place():
    result = hop(gait="alternating", duration=9.5)
    log = result.log
    assert result.summary["status"] == "ok", result.summary["reason"]
    stances = segments(log["phase"], 1)
    assert len(stances) >= 20
    legs = [int(log["stance_leg"][a]) for a, _ in stances]
    assert all(x != y for x, y in zip(legs, legs[1:]))
    heights = apexes(log)
    assert np.all(np.abs(heights[2:] - DESIGN_APEX) < 0.02), heights
    for a, _ in stances[2:]:  # the stance foot lands on the target planned the tick before
        leg = legs[stances.index((a, _))]
        error = np.linalg.norm(log["foot_pos"][a, leg, :2] - log["foot_targets"][a - 1, 0, :2])
        assert error < 0.02
    assert max(slips(log)) < 0.01
    assert tilt_deg(log)[log["t"] > 1.0].max() < 8.0  # from the second hop on
    assert_hops_within_limits(log, "biped3d")


# ----------------------------------------------------------------- any URDF
def test_point_foot_biped_hops_from_its_own_files():
    """biped3d_point (point feet, no ankles, other names and order) runs the same controller
    given only its URDF and robot.toml."""
    result = hop(robot="biped3d_point")
    log = result.log
    assert result.summary["status"] == "ok", result.summary["reason"]
    heights = apexes(log)
    assert len(heights) >= 10
    assert np.all(np.abs(heights[2:] - DESIGN_APEX) < 0.01), heights
    assert max(slips(log)) < 0.005
    # from the second hop on (dropped from rest, its first flight tilts it 7.5 degrees while the
    # legs reach for the floor)
    assert tilt_deg(log)[log["t"] > 1.0].max() < 5.0
    assert np.abs(log["com_pos"][:, :2]).max() < 0.10
    assert_hops_within_limits(log, "biped3d_point")
