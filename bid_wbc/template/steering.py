"""Joystick steering interface, paper Sec. III-G.

The joystick gives horizontal velocities (vx, vy) in the heading frame and a yaw rate; they are
integrated to a sway-free nominal CoM path and heading, extrapolated along the arc (constant
commands) to each predicted touch-down time, and offset by Delta x_com,TD along the heading's
lateral axis towards the side of the touching-down leg (left = +y of the heading frame).

Command shaping (an extension for robots with legs): the paper's joystick takes a new command
at once, and the dead-beat template then plans the next touch-down for it, a step the paper's
point mass can take and a multibody robot cannot (biped3d from standing to 2 m/s fell in
0.42 s).  With ``max_accel`` [m/s^2] and ``max_yaw_accel`` [rad/s^2] set, the commanded
velocity and yaw rate approach the typed ones at these rates (the velocity as a vector in the
heading frame), one :meth:`Joystick.integrate` at a time, so no user has to ramp a step.  With
``time_constant`` [s] too, the velocity's rate is min(max_accel, |v_typed - v| / time_constant):
the ramp ends in an exponential approach instead of a jump of the acceleration (biped3d from
standing to 3 m/s: touch-down error 13 cm after a pure 1 m/s^2 ramp's end, 4 cm with 0.5 s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from math import cos, sin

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
    ``yaw_rate`` [rad/s], the ones the path follows.  ``max_accel`` [m/s^2] and
    ``max_yaw_accel`` [rad/s^2] (None: a command takes effect at once, as in the paper) bound
    how fast ``vel`` and ``yaw_rate`` approach the typed command (``target_vel``,
    ``target_yaw_rate``); ``time_constant`` [s] (None: none) slows the velocity's approach to
    |target_vel - vel| / time_constant near the target.
    """

    pos: np.ndarray = field(default_factory=lambda: np.zeros(2))
    yaw: float = 0.0
    vel: np.ndarray = field(default_factory=lambda: np.zeros(2))
    yaw_rate: float = 0.0
    max_accel: float | None = None
    max_yaw_accel: float | None = None
    time_constant: float | None = None

    def __post_init__(self) -> None:
        self.pos = np.array(self.pos, dtype=float).reshape(2)
        self.vel = np.array(self.vel, dtype=float).reshape(2)
        self.target_vel = self.vel.copy()
        self.target_yaw_rate = float(self.yaw_rate)
        for name in ("max_accel", "max_yaw_accel", "time_constant"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}: must be > 0 or None")

    @property
    def shaped(self) -> bool:
        """Whether commands approach the typed ones at bounded rates."""
        return self.max_accel is not None or self.max_yaw_accel is not None

    def command(self, vel: np.ndarray, yaw_rate: float) -> None:
        """Set the typed joystick inputs (heading-frame velocity [m/s], yaw rate [rad/s]);
        without shaping they are the commands at once."""
        self.target_vel[0], self.target_vel[1] = vel[0], vel[1]
        self.target_yaw_rate = float(yaw_rate)
        if self.max_accel is None:
            self.vel[0], self.vel[1] = vel[0], vel[1]
        if self.max_yaw_accel is None:
            self.yaw_rate = self.target_yaw_rate

    def integrate(self, dt: float) -> None:
        """Advance the nominal path by ``dt`` [s] at the current commands (exact on the arc),
        then move shaped commands towards the typed ones by at most their rate times ``dt``."""
        vx, vy = self.vel.tolist()
        yaw, yaw_rate = self.yaw, self.yaw_rate
        # _arc_displacement(yaw, vx, vy, yaw_rate, dt), written out (once a tick)
        half = 0.5 * yaw_rate * dt
        scale = dt * (sin(half) / half if abs(half) > 1e-9 else 1.0 - half * half / 6.0)
        mid = yaw + half
        c, s = cos(mid), sin(mid)
        pos = self.pos
        x, y = pos.tolist()
        pos[0], pos[1] = x + scale * (c * vx - s * vy), y + scale * (s * vx + c * vy)  # += on floats
        self.yaw = yaw + yaw_rate * dt
        if self.max_accel is not None:  # on floats: the vector expressions entry by entry
            target_x, target_y = self.target_vel.tolist()
            step_x, step_y = target_x - vx, target_y - vy
            size = math.hypot(step_x, step_y)
            rate = self.max_accel if self.time_constant is None else \
                min(self.max_accel, size / self.time_constant)
            limit = rate * dt
            if size > limit:
                scale = limit / size
                step_x, step_y = step_x * scale, step_y * scale
            vel = self.vel
            vel[0], vel[1] = vx + step_x, vy + step_y  # += in place
        if self.max_yaw_accel is not None:
            limit = self.max_yaw_accel * dt
            self.yaw_rate += min(max(self.target_yaw_rate - self.yaw_rate, -limit), limit)

    def predict(self, horizon: float) -> tuple[np.ndarray, float]:
        """Nominal position (2,) [m] and heading [rad] ``horizon`` seconds ahead, constant commands."""
        dx, dy = _arc_displacement(self.yaw, self.vel[0], self.vel[1], self.yaw_rate, horizon)
        return np.array([self.pos[0] + dx, self.pos[1] + dy]), self.yaw + self.yaw_rate * horizon

    def touchdown_target(self, horizon: float, leg: int, sway_offset: float) -> np.ndarray:
        """Desired CoM position (2,) [m] at a touch-down of ``leg`` ``horizon`` seconds ahead."""
        return np.array(self.touchdown_xy(horizon, leg, sway_offset))

    def touchdown_xy(self, horizon: float, leg: int, sway_offset: float) -> tuple[float, float]:
        """:meth:`touchdown_target` as a tuple (x, y) of Python floats [m]."""
        vx, vy = self.vel.tolist()  # floats: faster than numpy's scalars, the same values
        x, y = self.pos.tolist()
        yaw0, yaw_rate = self.yaw, self.yaw_rate
        # _arc_displacement(yaw0, vx, vy, yaw_rate, horizon), written out (the planner asks
        # for two targets a tick)
        half = 0.5 * yaw_rate * horizon
        scale = horizon * (sin(half) / half if abs(half) > 1e-9 else 1.0 - half * half / 6.0)
        mid = yaw0 + half
        c, s = cos(mid), sin(mid)
        dx, dy = scale * (c * vx - s * vy), scale * (s * vx + c * vy)
        yaw = yaw0 + yaw_rate * horizon
        offset = float(sway_offset) if leg == LEFT else -float(sway_offset)  # sway_sign * offset
        return x + dx - sin(yaw) * offset, y + dy + cos(yaw) * offset

    def follow(self, com_xy: np.ndarray, horizon: float, leg: int, sway_offset: float,
               max_error: float) -> None:
        """Move the nominal path so that the CoM position ``com_xy`` (2,) [m] expected at a
        touch-down of ``leg`` ``horizon`` seconds ahead lies within ``max_error`` [m] of its
        target (:meth:`touchdown_target`): the path follows a robot pushed off it, and each
        stance's dead-beat return to the path is at most ``max_error``."""
        error = np.asarray(com_xy, dtype=float)[:2] - self.touchdown_target(horizon, leg,
                                                                           sway_offset)
        size = math.hypot(error[0], error[1])
        if size > max_error:
            self.pos += error * (1.0 - max_error / size)

    def absorb(self, vel_error: np.ndarray, max_error: float) -> np.ndarray:
        """Take the part of a CoM velocity error ``vel_error`` (2,) [m/s, world] beyond
        ``max_error`` [m/s] into the commanded velocity: the shaped command then returns to the
        typed one at ``max_accel`` instead of a stance having to undo a push at once.  Returns
        the part taken (2,) [m/s, world]."""
        error = np.asarray(vel_error, dtype=float)[:2]
        size = math.hypot(error[0], error[1])
        if size <= max_error:
            return np.zeros(2)
        excess = error * (1.0 - max_error / size)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        self.vel += (c * excess[0] + s * excess[1], -s * excess[0] + c * excess[1])
        return excess
