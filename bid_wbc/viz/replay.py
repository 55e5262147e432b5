"""Replay a recorded log in a (live) Meshcat viewer, at real-time speed by default."""
from __future__ import annotations

import time

import numpy as np

from ..errors import ConfigError
from .logio import check_log, decimate, frame_indices, log_row, log_terrain
from .scene import Scene, log_bounds


def replay(log: dict, vis, mass: float, realtime: bool = True, *, fps: float = 30.0,
           speed: float = 1.0, wait: bool = False, clock=time.perf_counter, sleep=time.sleep,
           robot=None, **scene_kwargs) -> int:
    """Draw ``log`` frame by frame (``fps`` frames per second of log time); return the frame count.

    realtime:
        Pace the frames at ``speed`` x wall-clock time (False: as fast as possible).
    wait:
        Block until a browser has connected to the server (``vis.wait()``) before the first
        frame, so the replay is not over before anyone watches it.
    robot:
        Overrides the log's ``robot`` entry of a multibody log (name, path or RobotModel).
    scene_kwargs:
        Passed to :class:`~bid_wbc.viz.scene.Scene` (gravity, style, camera, follow, ...).
    """
    _, model = check_log(log, robot)
    if not (speed > 0):
        raise ConfigError("speed", speed, "a positive playback speed factor")
    scene_kwargs.setdefault("terrain", log_terrain(log))
    scene = Scene(vis, mass, robot=model, **scene_kwargs)
    t = np.asarray(log["t"], dtype=float)
    scene.setup(bounds=log_bounds(log, scene.style.ground_margin),
                nominal_path=decimate(np.asarray(log["joystick_pos"]), t, 0.05))
    indices = frame_indices(t, fps)
    scene.update(log_row(log, int(indices[0])))
    if wait:
        vis.wait()
    wall0 = clock()
    for i, k in enumerate(indices):
        if realtime:
            ahead = (t[k] - t[0]) / speed - (clock() - wall0)
            if ahead > 0:
                sleep(ahead)
        scene.update(log_row(log, int(k)))
    return len(indices)
