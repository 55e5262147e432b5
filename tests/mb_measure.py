"""Measurements of multibody runs from a log's raw fields, independent of the controller.

The torso's attitude comes from the base quaternion in ``q`` (Pinocchio order x y z w), the CoM
from ``com_pos`` (Pinocchio on MuJoCo's state), contacts and ground forces from the simulator's
``foot_contact`` / ``foot_force``, feet from ``foot_pos`` (the sole frames, forward kinematics).
"""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from bid_wbc.resources import data_dir

G = 9.81


def segments(values, value):
    """(start, end) index pairs of the runs where ``values == value``."""
    mask = (np.asarray(values) == value).astype(int)
    edges = np.diff(np.r_[0, mask, 0])
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def stances(log):
    return segments(log["phase"], 1)


def apexes(log) -> np.ndarray:
    """Apex of each flight from the ballistic state at its first rising tick [m]."""
    out = []
    for a, b in segments(log["phase"], 0):
        zdot, z = log["com_vel"][a:b, 2], log["com_pos"][a:b, 2]
        rising = np.flatnonzero(zdot > 0)
        if len(rising) and b - a >= 5:
            i = rising[0]
            out.append(z[i] + zdot[i] ** 2 / (2 * G))
    return np.array(out)


def rotations(log) -> np.ndarray:
    return np.array([pin.Quaternion(q[6], q[3], q[4], q[5]).normalized().matrix()
                     for q in log["q"]])


def tilt_deg(log) -> np.ndarray:
    """Angle of the torso's z axis from vertical at every tick [deg]."""
    return np.degrees(np.arccos(np.clip(rotations(log)[:, 2, 2], -1.0, 1.0)))


def heading_error(log) -> np.ndarray:
    """Torso yaw minus the joystick's heading, wrapped to (-pi, pi] [rad]."""
    rot = rotations(log)
    yaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
    return np.angle(np.exp(1j * (yaw - log["joystick_yaw"])))


def stride_heading_errors(log, after: float = 2.0) -> np.ndarray:
    """|mean heading error| over each stride (a touch-down to the next of the same leg)."""
    error = heading_error(log)
    starts = [a for a, _ in stances(log) if log["t"][a] >= after]
    return np.array([abs(np.mean(error[a:b])) for a, b in zip(starts[:-2], starts[2:])])


def touchdown_errors(log, skip: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per stance after the first ``skip``: its start time, the horizontal distance of the CoM
    at touch-down from the ``com_td_target`` logged the tick before, and of the stance foot
    from the foot target logged the tick before [m]."""
    times, com, foot = [], [], []
    for a, _ in stances(log)[skip:]:
        leg = int(log["stance_leg"][a])
        times.append(log["t"][a])
        com.append(np.linalg.norm(log["com_pos"][a, :2] - log["com_td_target"][a - 1, :2]))
        foot.append(np.linalg.norm(log["foot_pos"][a, leg, :2] - log["foot_targets"][a - 1, 0, :2]))
    return np.array(times), np.array(com), np.array(foot)


def slips(log, skip: int = 0) -> list[float]:
    """Largest horizontal travel of each foot's sole centre during each of its contacts [m]."""
    out = []
    contact = log["foot_contact"].astype(bool)
    t0 = log["t"][stances(log)[skip][0]] if skip and len(stances(log)) > skip else -1.0
    for leg in (0, 1):
        for a, b in segments(contact[:, leg], 1):
            if log["t"][a] < t0:
                continue
            xy = log["foot_pos"][a:b, leg, :2]
            out.append(float(np.linalg.norm(xy - xy[0], axis=1).max()))
    return out


def force_tracking(log, skip: int = 2) -> np.ndarray:
    """Per stance: RMS(measured ground force - f_leg_des) / peak |f_leg_des| (5 ticks trimmed
    at each end: the contact's making and breaking)."""
    out = []
    for a, b in stances(log)[skip:]:
        desired = log["f_leg_des"][a + 5:b - 5]
        if not len(desired):
            continue
        measured = log["foot_force"][a + 5:b - 5].sum(axis=1)
        rms = np.sqrt(np.mean(np.sum((measured - desired) ** 2, axis=1)))
        out.append(rms / np.linalg.norm(desired, axis=1).max())
    return np.array(out)


def effort_limits(robot: str) -> np.ndarray:
    """The URDF's effort limits, read by Pinocchio itself."""
    folder = data_dir("robots") / robot
    urdf = next(folder.glob("*.urdf"))
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    return np.array(model.effortLimit[6:])


def assert_no_fallback_and_torques_within_limits(log, robot: str) -> None:
    assert np.all(log["qp_status"] != 2), "a QP fell back"
    limits = effort_limits(robot)
    assert np.all(np.abs(log["tau"]) <= limits * (1 + 1e-9)), "a torque beyond the URDF's effort"


def assert_one_foot_each_stance_alternating(log, after: float = 0.0) -> None:
    """MuJoCo's contacts: never both feet on the ground from ``after`` [s] on (a robot that
    starts standing on both feet: its first take-off), and the foot on the ground in the middle
    of each stance is the other one than in the stance before."""
    contact = log["foot_contact"].astype(bool)
    assert not contact[log["t"] >= after].all(axis=1).any(), "never both feet on the ground"
    feet = [int(np.flatnonzero(contact[(a + b) // 2])[0]) for a, b in stances(log)]
    assert all(x != y for x, y in zip(feet, feet[1:])), "the stance feet must alternate"


def mean_speed_last(log, seconds: float) -> float:
    late = log["t"] >= log["t"][-1] - seconds
    return float(np.linalg.norm(log["com_vel"][late, :2], axis=1).mean())


def is_finite_number(x) -> bool:
    return isinstance(x, float) and math.isfinite(x)
