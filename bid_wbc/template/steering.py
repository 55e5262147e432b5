"""Joystick steering interface, paper Sec. III-G.

The joystick gives horizontal velocities (vx, vy) in the heading frame and a yaw rate; they are
integrated to a sway-free nominal CoM path and heading, extrapolated along the arc (constant
commands) to each predicted touch-down time, and offset by Delta x_com,TD along the heading's
lateral axis towards the side of the touching-down leg (left = +y of the heading frame).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

LEFT, RIGHT = 0, 1


def _arc_displacement(yaw: float, vx: float, vy: float, yaw_rate: float, dt: float) -> tuple[float, float]:
    """World displacement [m] after ``dt`` [s] at constant heading-frame velocity and yaw rate.

    Integral of R(yaw + w s) [vx, vy] ds over [0, dt], written with sin(x)/x so that w -> 0 is exact.
    """
    half = 0.5 * yaw_rate * dt
    scale = dt * (math.sin(half) / half if abs(half) > 1e-9 else 1.0 - half * half / 6.0)
    mid = yaw + half
    c, s = math.cos(mid), math.sin(mid)
    return scale * (c * vx - s * vy), scale * (s * vx + c * vy)


def sway_sign(leg: int) -> float:
    """+1 for the left leg, -1 for the right leg (direction of the virtual hip)."""
    return 1.0 if leg == LEFT else -1.0


@dataclass
class Joystick:
    """Nominal (sway-free) CoM path and heading driven by joystick commands.

    ``pos`` [m] (2,), ``yaw`` [rad]; commands ``vel`` [m/s] (2,, heading frame) and
    ``yaw_rate`` [rad/s].
    """

    pos: np.ndarray = field(default_factory=lambda: np.zeros(2))
    yaw: float = 0.0
    vel: np.ndarray = field(default_factory=lambda: np.zeros(2))
    yaw_rate: float = 0.0

    def __post_init__(self) -> None:
        self.pos = np.array(self.pos, dtype=float).reshape(2)
        self.vel = np.array(self.vel, dtype=float).reshape(2)

    def command(self, vel: np.ndarray, yaw_rate: float) -> None:
        """Set the joystick inputs (heading-frame velocity [m/s], yaw rate [rad/s])."""
        self.vel[0], self.vel[1] = vel[0], vel[1]
        self.yaw_rate = float(yaw_rate)

    def integrate(self, dt: float) -> None:
        """Advance the nominal path by ``dt`` [s] at the current commands (exact on the arc)."""
        dx, dy = _arc_displacement(self.yaw, self.vel[0], self.vel[1], self.yaw_rate, dt)
        self.pos[0] += dx
        self.pos[1] += dy
        self.yaw += self.yaw_rate * dt

    def predict(self, horizon: float) -> tuple[np.ndarray, float]:
        """Nominal position (2,) [m] and heading [rad] ``horizon`` seconds ahead, constant commands."""
        dx, dy = _arc_displacement(self.yaw, self.vel[0], self.vel[1], self.yaw_rate, horizon)
        return np.array([self.pos[0] + dx, self.pos[1] + dy]), self.yaw + self.yaw_rate * horizon

    def touchdown_target(self, horizon: float, leg: int, sway_offset: float) -> np.ndarray:
        """Desired CoM position (2,) [m] at a touch-down of ``leg`` ``horizon`` seconds ahead."""
        dx, dy = _arc_displacement(self.yaw, self.vel[0], self.vel[1], self.yaw_rate, horizon)
        yaw = self.yaw + self.yaw_rate * horizon
        offset = sway_sign(leg) * sway_offset
        return np.array([self.pos[0] + dx - math.sin(yaw) * offset,
                         self.pos[1] + dy + math.cos(yaw) * offset])
