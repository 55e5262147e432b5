"""Live view of the closed loop: called every control tick, redraws at most ``fps`` times a second.

>>> vis, url = start_server()                                  # doctest: +SKIP
>>> view = LiveView(vis, mass=50.0, dt=0.001)                  # doctest: +SKIP
>>> for row in loop: view.on_tick(row)                         # doctest: +SKIP

Multibody runs: ``LiveView(vis, mass, dt, robot="biped3d")`` (or a row carrying ``robot``); the
URDF robot is drawn when the first row has ``q``, otherwise the point mass as before.
"""
from __future__ import annotations

import time

import numpy as np

from ..errors import ConfigError
from .logio import LogFormatError, robot_spec
from .scene import Scene

_PATH_SAMPLE_PERIOD = 0.05   # [s] between stored points of the nominal path
_PATH_REDRAW_PERIOD = 0.5    # [s] between redraws of the nominal-path ribbon


class LiveView:
    """Throttled live drawing of a running loop.

    vis:
        ``meshcat.Visualizer`` (e.g. from :func:`~bid_wbc.viz.server.start_server`).
    mass:
        Robot mass [kg] (force arrow: 1 m per body weight).
    dt:
        Control period [s]; used for the time when a row carries no ``t``.
    realtime:
        Sleep so that simulated time advances no faster than wall-clock time.
    fps:
        Maximum redraw rate [1/s] (simulated time when ``realtime``, wall-clock time otherwise).
    wait:
        At the first tick, draw it and block until a browser has connected (``vis.wait()``).
    robot:
        The multibody robot (RobotModel, name or ``robot.toml`` path) drawn from the rows' ``q``;
        default: the first row's ``robot`` entry.  Ignored when the rows have no ``q``.
    scene_kwargs:
        Passed to :class:`~bid_wbc.viz.scene.Scene` (gravity, style, camera, follow, ...).
    """

    def __init__(self, vis, mass: float, dt: float, realtime: bool = True, *, fps: float = 30.0,
                 wait: bool = False, clock=time.perf_counter, sleep=time.sleep, robot=None,
                 **scene_kwargs):
        if not (dt > 0):
            raise ConfigError("dt", dt, "a positive control period [s]")
        if not (fps > 0):
            raise ConfigError("fps", fps, "a positive redraw rate [1/s]")
        self.scene = Scene(vis, mass, **scene_kwargs)
        self._mass, self._robot, self._scene_kwargs = mass, robot, scene_kwargs
        self.dt = float(dt)
        self.realtime = bool(realtime)
        self.wait = bool(wait)
        self.frame_period = 1.0 / float(fps)
        self.frames_drawn = 0
        self.ticks = 0
        self._clock, self._sleep = clock, sleep
        self._t0 = self._wall0 = None
        self._t_next = -np.inf          # simulated time of the next due frame
        self._wall_drawn = -np.inf
        self._t_path_sample = self._t_path_drawn = -np.inf
        self._path: list[np.ndarray] = []

    def on_tick(self, row: dict) -> None:
        """Take one control tick's row; redraw if a frame is due (and keep real-time speed)."""
        t = float(row["t"]) if "t" in row else self.ticks * self.dt
        self.ticks += 1
        if self._t0 is None:
            if "q" in row and not self.scene.multibody:
                self._use_robot(row)
            com = np.asarray(row["com_pos"], dtype=float)
            h = self.scene.style.live_ground_half_extent
            self.scene.setup(bounds=(com[0] - h, com[0] + h, com[1] - h, com[1] + h))
            if self.wait:
                self.scene.update(row)
                self.scene.vis.wait()
            self._t0, self._wall0 = t, self._clock()
        if "joystick_pos" in row and t - self._t_path_sample >= _PATH_SAMPLE_PERIOD - 1e-12:
            self._path.append(np.asarray(row["joystick_pos"], dtype=float).copy())
            self._t_path_sample = t
        if self.realtime:
            if t < self._t_next - 1e-9:
                return
            # frames on the grid t0 + n / fps, so the average rate is exactly fps
            self._t_next = self._t0 + (np.floor((t - self._t0) / self.frame_period + 1e-9) + 1) * self.frame_period
            ahead = (t - self._t0) - (self._clock() - self._wall0)
            if ahead > 0:
                self._sleep(ahead)
        else:
            now = self._clock()
            if self.frames_drawn and now - self._wall_drawn < self.frame_period:
                return
            self._wall_drawn = now
        self._draw(row, t)

    def _use_robot(self, row: dict) -> None:
        robot = self._robot if self._robot is not None else robot_spec(row.get("robot"))
        if robot is None:
            raise LogFormatError("LiveView robot", None,
                                 "rows with q need LiveView(..., robot=NAME) or a 'robot' key")
        self.scene = Scene(self.scene.vis, self._mass, robot=robot, **self._scene_kwargs)

    def _draw(self, row: dict, t: float) -> None:
        if len(self._path) >= 2 and t - self._t_path_drawn >= _PATH_REDRAW_PERIOD - 1e-9:
            self.scene.set_nominal_path(np.array(self._path))
            self._t_path_drawn = t
        self.scene.update(row)
        self.frames_drawn += 1
