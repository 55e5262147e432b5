"""Meshcat views of the running robot: live, replayed, or as a static HTML recording.

Public API (the CLI calls these):

* :func:`start_server` -> ``(vis, url)``: loopback-only Meshcat server; :func:`stop_server`.
* :class:`LiveView` ``(vis, mass, dt, realtime=True, robot=None)`` with ``on_tick(row)``.
* :func:`replay` ``(log, vis, mass, realtime=True, robot=None)`` for ``bid-wbc view LOG.npz``.
* :func:`write_html` ``(log, path, mass, fps=30, note=None, robot=None) -> Path``:
  self-contained HTML animation (written whole or not at all); :func:`html_page` its text.
* :func:`load_log` ``(path, robot=None) -> dict``; :func:`log_row` ``(log, k) -> dict``;
  :func:`check_log` ``(log, robot=None) -> (N, RobotModel | None)``.
* :class:`Scene` (``setup``, ``update(row, frame=None)``), :class:`UrdfRobot` (URDF robots).

Multibody runs (log/rows with ``q``): the robot named by ``robot`` (default: the log's ``robot``
entry) is drawn from its URDF at each ``q`` (:mod:`bid_wbc.viz.robot_layer`); point-mass logs
are drawn as before.
"""
from .camera import set_camera_position
from .live import LiveView
from .logio import LogFormatError, check_log, frame_indices, load_log, log_row, validate_log
from .recording import html_page, record, write_html
from .replay import replay
from .nodes import NodeState
from .scene import Scene
from .server import ViewerServerError, start_server, stop_server
from .style import DEFAULT_CAMERA, DEFAULT_LOOK_HEIGHT, Style
from .window import RecordingWindow


def __getattr__(name):
    # pinocchio is imported only when a URDF robot is wanted
    if name == "UrdfRobot":
        from .urdf import UrdfRobot
        return UrdfRobot
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DEFAULT_CAMERA", "DEFAULT_LOOK_HEIGHT", "LiveView", "LogFormatError", "NodeState",
    "RecordingWindow", "Scene", "Style", "UrdfRobot", "ViewerServerError", "check_log", "frame_indices",
    "html_page", "load_log", "log_row", "record", "replay", "set_camera_position", "start_server",
    "stop_server", "validate_log", "write_html",
]
