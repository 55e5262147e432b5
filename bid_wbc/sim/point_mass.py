"""The paper's robot (Sec. IV): a 3D point mass with two massless point feet.

The CoM moves under the leg force, the external force and gravity; each control tick the force
is held constant and the motion is integrated exactly (x += v dt + a dt^2 / 2, v += a dt).  The
feet are massless: a swing foot follows its reference exactly; a stance foot stays where it
touched down until the stance ends.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError


class PointMassBiped:
    """State and exact per-tick integration of the point-mass biped.

    ``mass`` [kg], ``gravity`` [m/s^2] (acting along -z); ``max_leg_length`` [m] or None (the
    paper ran without a limit); positions [m], velocities [m/s], forces [N].
    """

    def __init__(self, mass: float, gravity: float, com_pos: np.ndarray, com_vel: np.ndarray,
                 feet: np.ndarray, max_leg_length: float | None = None):
        if not mass > 0:
            raise ConfigError("mass", mass, "must be > 0 [kg]")
        if max_leg_length is not None and not max_leg_length > 0:
            raise ConfigError("max_leg_length", max_leg_length, "must be > 0 [m] or unset")
        self.mass = float(mass)
        self.gravity = np.array([0.0, 0.0, -float(gravity)])
        self.com_pos = np.array(com_pos, dtype=float).reshape(3)
        self.com_vel = np.array(com_vel, dtype=float).reshape(3)
        self.feet = np.array(feet, dtype=float).reshape(2, 3)
        self.stance_leg = -1
        self.max_leg_length = max_leg_length

    def place_feet(self, foot_refs: np.ndarray, stance_leg: int) -> None:
        """Move the massless feet for this tick: the swing feet to their references; a new stance
        foot lands at its reference and then stays there."""
        for leg in (0, 1):
            if leg == stance_leg and self.stance_leg == stance_leg:
                continue  # the stance foot does not move
            self.feet[leg] = foot_refs[leg]
        self.stance_leg = stance_leg

    def leg_length(self) -> float:
        """Distance CoM - stance foot [m] (0 in flight)."""
        if self.stance_leg < 0:
            return 0.0
        d = self.com_pos - self.feet[self.stance_leg]
        return math.sqrt(d @ d)

    def leg_length_exceeded(self) -> bool:
        """Whether the stance leg is longer than the configured limit."""
        return self.max_leg_length is not None and self.leg_length() > self.max_leg_length

    def step(self, f_leg: np.ndarray, f_ext: np.ndarray, dt: float) -> None:
        """Integrate one tick with constant leg and external forces (exact for this hold)."""
        acc = (f_leg + f_ext) / self.mass + self.gravity
        self.com_pos += self.com_vel * dt + 0.5 * dt * dt * acc
        self.com_vel += acc * dt
