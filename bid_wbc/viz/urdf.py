"""URDF robots in the same Meshcat scene: a thin wrapper over ``pinocchio.visualize.MeshcatVisualizer``.

>>> robot = UrdfRobot(vis, "robots/biped/biped.urdf", root_joint=pin.JointModelFreeFlyer())  # doctest: +SKIP
>>> robot.display(q)                                   # live                               # doctest: +SKIP
>>> with anim.at_frame(vis, i) as frame:               # inside a meshcat Animation          # doctest: +SKIP
...     robot.display(q, frame=frame)

Notes (pin 4.1.0 + meshcat 0.3.2): pinocchio's camera helpers (``setCameraTarget``,
``setCameraPosition``, ...) call methods meshcat 0.3.2 lacks and raise AttributeError; set the
camera with :func:`set_camera_position` instead.  Inside an animation, a transform cannot carry a
scale, so geometry with a non-unit ``meshScale`` gets a separate ``scale`` track.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pinocchio.visualize  # noqa: F401  (pin 4 needs the explicit import)
from meshcat.animation import AnimationFrameVisualizer
from pinocchio.visualize import MeshcatVisualizer

from ..errors import ConfigError
from .camera import set_camera_position  # noqa: F401  (re-exported for URDF users)

class _AnimatableMeshcatVisualizer(MeshcatVisualizer):
    """MeshcatVisualizer whose ``viewer`` may be an animation frame (``anim.at_frame(vis, i)``)."""

    def updatePlacements(self, geometry_type):
        if not isinstance(self.viewer, AnimationFrameVisualizer):
            return super().updatePlacements(geometry_type)
        if geometry_type == pin.GeometryType.VISUAL:
            geom_model, geom_data = self.visual_model, self.visual_data
        else:
            geom_model, geom_data = self.collision_model, self.collision_data
        pin.updateGeometryPlacements(self.model, self.data, geom_model, geom_data)
        for index, geometry in enumerate(geom_model.geometryObjects):
            node = self.viewer[self.getViewerNodeName(geometry, geometry_type)]
            node.set_transform(geom_data.oMg[index].homogeneous)
            scale = np.asarray(geometry.meshScale, dtype=float)
            if not np.allclose(scale, 1.0):
                node.set_property("scale", "vector3", [float(s) for s in scale])


class UrdfRobot:
    """A URDF robot drawn in ``vis`` under ``name`` (``<vis path>/<name>/visuals/<geometry>``).

    vis:
        ``meshcat.Visualizer`` (live or on a RecordingWindow).
    urdf_path:
        The URDF file; meshes are resolved through ``package_dirs``.
    root_joint:
        e.g. ``pin.JointModelFreeFlyer()`` for a floating base; None for a fixed base.
    collisions:
        Also send the collision geometry (hidden); off by default (it would double the size of
        an HTML recording).

    The nodes live under ``vis``: with ``vis = scene.root`` (``/meshcat/bid``) the robot moves
    with the scene root (the followed view of :class:`~bid_wbc.viz.scene.Scene`).
    """

    def __init__(self, vis, urdf_path, *, package_dirs=None, root_joint=None, name: str = "robot",
                 collisions: bool = False):
        urdf_path = Path(urdf_path)
        if not urdf_path.is_file():
            raise ConfigError("urdf_path", str(urdf_path), "an existing URDF file")
        dirs = [str(p) for p in (package_dirs or [urdf_path.parent])]
        if root_joint is None:
            model, collision, visual = pin.buildModelsFromUrdf(str(urdf_path), dirs)
        else:
            model, collision, visual = pin.buildModelsFromUrdf(str(urdf_path), dirs, root_joint)
        self.vis = vis
        self.name = name
        self.viz = _AnimatableMeshcatVisualizer(model, collision if collisions else None, visual)
        self.viz.initViewer(viewer=vis)
        self.viz.loadViewerModel(rootNodeName=name)

    @property
    def model(self) -> pin.Model:
        return self.viz.model

    @property
    def data(self) -> pin.Data:
        return self.viz.data

    def neutral(self) -> np.ndarray:
        """Neutral configuration q of the model."""
        return pin.neutral(self.model)

    def geometry_paths(self) -> list[str]:
        """Absolute meshcat paths of the visual geometry nodes."""
        return [self.vis[self.viz.getViewerNodeName(g, pin.GeometryType.VISUAL)].path.lower()
                for g in self.viz.visual_model.geometryObjects]

    def node_names(self) -> list[str]:
        """Paths of the visual geometry nodes relative to ``vis`` (``'<name>/visuals/<geometry>'``)."""
        return [self.viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
                for g in self.viz.visual_model.geometryObjects]

    def placements(self, q) -> list[tuple[str, np.ndarray, tuple[float, float, float] | None]]:
        """(node name relative to ``vis``, 4x4 world placement oMg [m], mesh scale or None if
        unit) of every visual geometry at configuration ``q``; sends nothing."""
        q = self._check_q(q)
        pin.forwardKinematics(self.model, self.data, q)
        geom_model, geom_data = self.viz.visual_model, self.viz.visual_data
        pin.updateGeometryPlacements(self.model, self.data, geom_model, geom_data)
        out = []
        for index, (geometry, node) in enumerate(zip(geom_model.geometryObjects, self.node_names())):
            scale = np.asarray(geometry.meshScale, dtype=float)
            out.append((node, geom_data.oMg[index].homogeneous.copy(),
                        None if np.allclose(scale, 1.0) else tuple(float(s) for s in scale)))
        return out

    def _check_q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,):
            raise ConfigError("q.shape", q.shape, f"({self.model.nq},) for this model")
        return q

    def display(self, q, frame: AnimationFrameVisualizer | None = None) -> None:
        """Place the robot at configuration ``q``: live, or into ``frame = anim.at_frame(vis, i)``."""
        q = self._check_q(q)
        if frame is None:
            self.viz.display(q)
            return
        if not isinstance(frame, AnimationFrameVisualizer):
            raise ConfigError("frame", type(frame).__name__, "an Animation.at_frame(vis, i) view")
        saved = self.viz.viewer
        self.viz.viewer = AnimationFrameVisualizer(frame.animation, self.vis.path, frame.current_frame)
        try:
            self.viz.display(q)
        finally:
            self.viz.viewer = saved
