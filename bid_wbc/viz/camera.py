"""Meshcat's default camera, set through its scene path (meshcat 0.3.2 has no camera API).

pinocchio's ``MeshcatVisualizer.setCameraPosition`` / ``setCameraTarget`` call methods that
meshcat 0.3.2 lacks (AttributeError); this sets the property the viewer reads instead.
"""
from __future__ import annotations

CAMERA_PATH = "/Cameras/default/rotated/<object>"


def set_camera_position(vis, position) -> None:
    """Place the camera at ``position`` (world frame, z up) [m]; it keeps looking at the origin."""
    x, y, z = (float(c) for c in position)
    # the camera lives in a frame rotated to three.js' y-up convention: (x, y, z) -> (x, z, -y)
    vis[CAMERA_PATH].set_property("position", [x, z, -y])
