"""The one interface every simulated robot (plant) offers the closed loop.

A plant gives what a real robot's sensors give and takes what a real robot's actuators take:

* :meth:`Plant.measure` -> :class:`Measurement`: base pose and twist and joint positions and
  velocities as Pinocchio's ``q``, ``v``; a contact flag per foot; the measured ground force on
  each foot (for logs and checks, never for the controller's state estimate);
* :meth:`Plant.step` applies a command (a CoM force [N] for the point mass, joint torques [N m]
  for a multibody robot) and an external world-frame force [N] on the base for one control
  period;
* :meth:`Plant.fell` says whether the robot has fallen (a reason) after the last step;
* :meth:`Plant.applied_force` gives the ground force that acted on the robot during the last
  step [N], and ``applied_command`` the command it applied (a delayed plant's is older).

The template and the tracker never see the simulator: an estimator
(:mod:`bid_wbc.estimation`) turns the measurement into the CoM state.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np

from ..errors import ConfigError
from ..floats import floats

MAX_TILT = math.radians(60.0)
"""A floating base (the torso) tilted further than this from upright has fallen [rad]."""


class Measurement(NamedTuple):
    """What the plant's sensors give at the start of a control tick.

    Attributes:
        q: (nq,) Pinocchio configuration (free flyer: [x, y, z, qx, qy, qz, qw, joints]).
        v: (nv,) Pinocchio velocity (free flyer: base linear and angular velocity in the base
            frame, then the joint velocities).
        foot_contact: (2,) bool, left and right foot touch the ground.
        foot_force: (2, 3) ground force on the left and right foot, world frame [N].
        feet: (2, 3) foot positions [m] of a plant whose feet are not part of ``q`` (the point
            mass on terrain), else None.
    """

    q: np.ndarray
    v: np.ndarray
    foot_contact: np.ndarray
    foot_force: np.ndarray
    feet: np.ndarray | None = None


class Plant(Protocol):
    """A simulated robot stepped by the loop once per control period ``dt`` [s]."""

    dt: float

    def measure(self) -> Measurement:
        """The sensor values at the current time."""

    def step(self, command, f_ext: np.ndarray) -> None:
        """Apply ``command`` and the external force ``f_ext`` (3,) [N] for one period."""

    def fell(self, measurement: Measurement) -> str | None:
        """Why the robot (measured after the last step) has fallen, or None."""

    def applied_force(self, measurement: Measurement) -> np.ndarray:
        """Ground force on the robot during the last step (3,) [N] (``measurement``: after it)."""


def substeps_per_period(timestep: float, dt: float, engine: str, source: str | None) -> int:
    """Number of simulator steps of ``timestep`` [s] per control period ``dt`` [s]; a
    ConfigError naming ``<engine>.timestep`` when ``dt`` is not a whole multiple of it
    (``engine``: the robot.toml table, "mujoco" or "drake")."""
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ConfigError("dt", dt, "the control period must be > 0 [s]")
    ratio = dt / timestep
    substeps = round(ratio)
    if substeps < 1 or abs(ratio - substeps) > 1e-9 * max(1.0, ratio):
        name = {"mujoco": "MuJoCo", "drake": "Drake"}.get(engine, engine)
        raise ConfigError(f"{engine}.timestep", timestep, f"the control period dt = {dt:g} s "
                          f"must be a whole multiple of the {name} timestep", source)
    return substeps


def tilt_fall(q: np.ndarray) -> str | None:
    """Why a floating base whose Pinocchio configuration is ``q`` (quaternion x y z w at
    ``q[3:7]``) has fallen: tilted more than :data:`MAX_TILT` from upright; else None."""
    qx, qy, qz, qw = floats(q[3:7])  # Python floats: numpy's scalars' numbers, faster
    cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy) / (qx * qx + qy * qy + qz * qz + qw * qw)
    tilt = math.acos(min(1.0, max(-1.0, cos_tilt)))
    if tilt > MAX_TILT:
        return f"torso tilt {math.degrees(tilt):.0f} degrees exceeds 60"
    return None
