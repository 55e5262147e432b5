"""The URDF robot of a multibody run inside the :class:`~bid_wbc.viz.scene.Scene`.

The robot (``bid_wbc.robot.load_robot``) is drawn with :class:`~bid_wbc.viz.urdf.UrdfRobot`
under the scene root at ``<root>/robot/visuals/<geometry>``, so the followed view's root
translation moves it with the rest of the scene.  :meth:`RobotLayer.states` turns a
configuration q into :class:`~bid_wbc.viz.nodes.NodeState` entries (one world placement oMg per
visual geometry, as ``pin.updateGeometryPlacements`` computes it), which the scene sends live or
into animation frames like its own nodes (only changed transforms are sent live).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import ConfigError
from ..robot import RobotModel, load_robot, mesh_package_dirs
from .nodes import NodeState
from .urdf import UrdfRobot

#: scene key of the robot's subtree
ROBOT_KEY = "robot"


def _root_joint(robot: RobotModel):
    if robot.root_joint == "free_flyer":
        return pin.JointModelFreeFlyer()
    if robot.root_joint == "translation":
        return pin.JointModelTranslation()
    return None


class RobotLayer:
    """A robot (RobotModel, or a name / ``robot.toml`` path for ``load_robot``) in the scene."""

    def __init__(self, robot):
        self.robot = robot if isinstance(robot, RobotModel) else load_robot(robot)
        self.urdf: UrdfRobot | None = None

    @property
    def nq(self) -> int:
        return self.robot.nq

    def setup(self, root_vis) -> None:
        """Send the robot's visual geometry under ``root_vis`` (the scene root)."""
        urdf = self.robot.urdf_path
        self.urdf = UrdfRobot(root_vis, urdf, package_dirs=mesh_package_dirs(urdf),
                              root_joint=_root_joint(self.robot), name=ROBOT_KEY)
        if self.urdf.model.nq != self.robot.nq:
            raise ConfigError("robot", self.robot.name,
                              f"URDF model has nq = {self.urdf.model.nq}, robot.toml's {self.robot.nq}")

    def states(self, q) -> dict[str, NodeState]:
        """Node key (relative to the scene root) -> NodeState at configuration ``q``.

        A free-flyer quaternion is normalised; a non-finite q (or a zero quaternion) hides the
        robot instead of drawing garbage.
        """
        if self.urdf is None:
            raise ConfigError("robot layer", "not set up", "call Scene.setup() first")
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise ConfigError("q.shape", q.shape, f"({self.nq},) for robot {self.robot.name!r}")
        ok = bool(np.all(np.isfinite(q)))
        if ok and self.robot.root_joint == "free_flyer":
            norm = float(np.linalg.norm(q[3:7]))
            ok = norm > 1e-9
            if ok:
                q = q.copy()
                q[3:7] /= norm
        states = {ROBOT_KEY: NodeState(visible=ok)}
        if ok:
            for node, placement, scale in self.urdf.placements(q):
                states[node] = NodeState(placement, scale)
        return states
