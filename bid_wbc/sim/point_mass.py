"""The paper's robot (Sec. IV): a 3D point mass with two massless point feet.

The CoM moves under the leg force, the external force and gravity; each control tick the force
is held constant and the motion is integrated exactly (x += v dt + a dt^2 / 2, v += a dt).  The
feet are massless: a swing foot follows its reference exactly; a stance foot stays where it
touched down until the stance ends.

With a ``ground`` (:class:`bid_wbc.sim.ground.PlantGround`, terrain) no foot goes below the
ground under it: a swing foot that meets the ground early stops there and its contact is
sensed (a foot touches when it is on the ground, the stance foot always); the foot of a new
stance lands on the ground under its reference.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import ConfigError
from ..floats import floats, new_named_tuple as _new
from .plant import Measurement




_CONTACTS = {leg: np.array((leg == 0, leg == 1)) for leg in (-1, 0, 1)}
"""The contact flags (2,) bool with the stance foot ``leg`` (-1: none) on the ground."""


class PointMassCommand(NamedTuple):
    """What the point mass takes for one tick: the leg force on the CoM ``f_leg`` (3,) [N] and
    where the massless feet go, ``foot_refs`` (2, 3) [m], with the stance leg (-1 in flight)."""

    f_leg: np.ndarray
    foot_refs: np.ndarray
    stance_leg: int


class PointMassBiped:
    """State and exact per-tick integration of the point-mass biped (a :class:`Plant`).

    ``mass`` [kg], ``gravity`` [m/s^2] (acting along -z); ``dt`` [s] control period; positions
    [m], velocities [m/s], forces [N].  Its Pinocchio model (robots/point_mass_biped) has a translation root, so
    the measured ``q``, ``v`` are the CoM position and velocity.
    """

    def __init__(self, mass: float, gravity: float, com_pos: np.ndarray, com_vel: np.ndarray,
                 feet: np.ndarray, dt: float, ground=None, leg_limit: float = math.inf):
        """``ground``: a :class:`~bid_wbc.sim.ground.PlantGround` (terrain) or None (the flat
        floor); ``leg_limit`` [m]: on terrain, a stance leg longer than this has fallen (a foot
        the CoM has run away from)."""
        if not mass > 0:
            raise ConfigError("mass", mass, "must be > 0 [kg]")
        self.mass = float(mass)
        self.gravity = np.array([0.0, 0.0, -float(gravity)])
        self._gravity = self.gravity.tolist()
        self.com_pos = np.array(com_pos, dtype=float).reshape(3)
        self.com_vel = np.array(com_vel, dtype=float).reshape(3)
        self.feet = np.array(feet, dtype=float).reshape(2, 3)
        self.stance_leg = -1
        self.dt = float(dt)
        self.f_leg = np.zeros(3)
        self.ground = ground
        self.leg_limit = float(leg_limit)

    def measure(self) -> Measurement:
        """CoM position and velocity as (q, v); the stance foot's contact flag and its force."""
        stance_leg = self.stance_leg
        contact = _CONTACTS[stance_leg].copy()  # np.array((stance_leg == 0, stance_leg == 1))
        if self.ground is not None:
            for leg in (0, 1):
                x, y, z = self.feet[leg]
                contact[leg] |= z <= self.ground.height(x, y) + 1e-9
        foot_force = np.zeros((2, 3))
        if stance_leg >= 0:
            foot_force[stance_leg] = self.f_leg
        feet = self.feet.copy() if self.ground is not None else None
        # step() replaces com_pos and com_vel by new arrays: these stay the measured values
        # Measurement(...) without the NamedTuple's Python-level __new__ (once a tick)
        return _new(Measurement, (self.com_pos, self.com_vel, contact, foot_force, feet))

    @property
    def applied_command(self) -> np.ndarray:
        """The leg force of the last step [N]."""
        return self.f_leg

    def applied_force(self, measurement: Measurement) -> np.ndarray:
        """The leg force that acted on the CoM during the last step [N]."""
        return self.f_leg

    def fell(self, measurement: Measurement) -> str | None:
        """On terrain: a stance foot down in the void between stepping stones, or a stance leg
        longer than ``leg_limit``, has fallen.  On the flat floor the paper's point mass never
        falls here."""
        ground = self.ground
        if ground is None or self.stance_leg < 0:
            return None
        foot = self.feet[self.stance_leg]
        if ground.terrain.kind == "stones" and foot[2] <= ground.current.floor + 1e-9:
            return f"stance foot at ({foot[0]:.3f}, {foot[1]:.3f}) m missed the stones"
        d = measurement.q[:3] - foot
        length = math.sqrt(d @ d)
        if not length <= self.leg_limit:
            return f"stance leg {length:.3g} m longer than {self.leg_limit:g} m on terrain"
        return None

    def feet_for(self, foot_refs: np.ndarray, stance_leg: int) -> np.ndarray:
        """Where the feet are this tick for these references (2, 3) [m]: on the flat floor the
        references; on terrain where they land (the feet are placed now, as :meth:`step` would
        place them)."""
        if self.ground is None:
            return foot_refs
        self.place_feet(foot_refs, stance_leg)
        return self.feet.copy()

    def place_feet(self, foot_refs: np.ndarray, stance_leg: int) -> None:
        """Move the massless feet for this tick: the swing feet to their references; a new stance
        foot lands at its reference and then stays there."""
        ground = self.ground
        if ground is None and (stance_leg < 0 or self.stance_leg != stance_leg):
            self.feet[:] = foot_refs  # no stance foot held: both feet move (one copy)
            self.stance_leg = stance_leg
            return
        for leg in (0, 1):
            if leg == stance_leg and self.stance_leg == stance_leg:
                continue  # the stance foot does not move
            self.feet[leg] = foot_refs[leg]
            if ground is not None:
                x, y, z = self.feet[leg]
                self.feet[leg, 2] = max(z, ground.height(x, y))
        if ground is not None and stance_leg >= 0 and self.stance_leg != stance_leg:
            ground.touched_down()
        self.stance_leg = stance_leg

    def step(self, command: PointMassCommand, f_ext: np.ndarray) -> None:
        """Place the feet, then integrate one tick with constant leg and external forces
        (exact for this hold)."""
        self.place_feet(command.foot_refs, command.stance_leg)
        f_leg = command.f_leg
        self.f_leg = f_leg
        dt, mass = self.dt, self.mass
        hold = 0.5 * dt * dt
        # acc = (f_leg + f_ext) / m + g, pos += vel dt + dt^2 / 2 acc, vel += acc dt, written per
        # axis with the same floating-point operations as the array expressions (3-vectors: the
        # floats are faster than numpy); new arrays, so that a measurement keeps its values
        fx, fy, fz = floats(f_leg)
        ex, ey, ez = floats(f_ext)
        gx, gy, gz = self._gravity
        ax, ay, az = (fx + ex) / mass + gx, (fy + ey) / mass + gy, (fz + ez) / mass + gz
        x, y, z = self.com_pos.tolist()
        vx, vy, vz = self.com_vel.tolist()
        self.com_pos = np.array((x + (vx * dt + hold * ax), y + (vy * dt + hold * ay),
                                 z + (vz * dt + hold * az)))
        self.com_vel = np.array((vx + ax * dt, vy + ay * dt, vz + az * dt))
