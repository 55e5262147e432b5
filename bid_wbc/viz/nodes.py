"""What one node of the scene shows at one instant: :class:`NodeState`.

The :class:`~bid_wbc.viz.scene.Scene` and the robot layer (:mod:`bid_wbc.viz.robot_layer`) both
describe their nodes with it; the scene sends the states live or into animation frames.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NodeState:
    """What one node shows at one instant: rigid transform, scale, visibility (None = keep)."""

    transform: np.ndarray | None = None
    scale: tuple[float, float, float] | None = None
    visible: bool | None = None
