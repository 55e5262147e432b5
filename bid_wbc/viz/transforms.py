"""Small homogeneous-transform helpers for the Meshcat scene (world frame, z up).

Meshcat (three.js) primitives follow three.js conventions: a ``Cylinder`` has its axis along its
local **y** axis and is centred on its origin.  :func:`rotation_y_to` builds the rotation that
turns that axis onto a direction of the world.
"""
from __future__ import annotations

import numpy as np

_EPS = 1e-12


def homogeneous(rotation: np.ndarray | None = None, translation=None) -> np.ndarray:
    """4x4 transform from a 3x3 rotation (default identity) and a translation [m]."""
    matrix = np.eye(4)
    if rotation is not None:
        matrix[:3, :3] = rotation
    if translation is not None:
        matrix[:3, 3] = np.asarray(translation, dtype=float)[:3]
    return matrix


def translation(vector) -> np.ndarray:
    """4x4 pure translation by ``vector`` [m]."""
    return homogeneous(None, vector)


def rotation_z(angle: float) -> np.ndarray:
    """3x3 rotation about the world z axis by ``angle`` [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_y_to(direction) -> np.ndarray:
    """3x3 rotation R with R @ e_y = direction / |direction| (Rodrigues' formula).

    A zero (or non-finite) direction gives the identity.  The antiparallel case (direction
    along -y) is a half turn about x.
    """
    d = np.asarray(direction, dtype=float)
    norm = float(np.linalg.norm(d))
    if not np.isfinite(norm) or norm < _EPS:
        return np.eye(3)
    d = d / norm
    e_y = np.array([0.0, 1.0, 0.0])
    axis = np.cross(e_y, d)
    sin_angle = float(np.linalg.norm(axis))
    cos_angle = float(np.dot(e_y, d))
    if sin_angle < 1e-9:
        if cos_angle > 0.0:
            return np.eye(3)
        return np.diag([1.0, -1.0, -1.0])
    k = axis / sin_angle
    k_cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + sin_angle * k_cross + (1.0 - cos_angle) * (k_cross @ k_cross)


def segment_pose(start, end) -> tuple[np.ndarray, float]:
    """Pose of a unit y-cylinder spanning [start, end]: (4x4 transform at ``start``, length [m]).

    The transform's y axis points from ``start`` to ``end``; scale the node's y by the length.
    """
    start = np.asarray(start, dtype=float)
    vector = np.asarray(end, dtype=float) - start
    return homogeneous(rotation_y_to(vector), start), float(np.linalg.norm(vector))
