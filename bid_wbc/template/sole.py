"""The sole of a robot's foot, as the template on terrain needs it.

The paper's foot is a point: a foothold ``margin`` from an edge keeps the foot on its support.
A multibody robot's foot stands on its contact points (biped3d: the four sole corners,
+-0.10 m along and +-0.04 m across the foot), and all of them must be on the support.  The
template places the foot frame (the sole centre, where the mean CMP goes); a contact point
lies at most :attr:`Sole.radius` from it horizontally, whatever the foot's yaw.  So a foothold
``margin + radius`` from every edge keeps each contact point at least ``margin`` inside its
support (:meth:`Sole.footholds`), and the swing foot clears an edge when the disc of that
radius around its path does (:mod:`bid_wbc.template.clearance`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


COP_MARGIN = 0.02
"""On a stone, a stance's mean CMP (its centre of pressure) stays this far inside the sole's
contact points [m]."""
PLACEMENT_MARGIN = 0.01
"""On a stone, a foothold keeps this much more from the edges than the terrain's margin [m]: the
foot lands within about a centimetre of its target (biped3d: with none, a contact point of
seeds 1 and 4 of stepping_stones_sole ended 1.3-1.6 cm inside its stone, against the 2 cm
margin; with 1 cm, 2.2-2.4 cm)."""


@dataclass(frozen=True)
class Sole:
    """The footprint of a foot: ``radius`` [m], the largest horizontal distance of a contact
    point from the foot frame."""

    radius: float
    half: tuple[float, float] | None = None
    """The largest |x| and |y| [m] of a contact point in the foot frame (None: the disc)."""

    @classmethod
    def of_points(cls, points) -> "Sole | None":
        """The sole of the feet whose contact points (one (k, 3) array [m] per foot, in the foot
        frame) are ``points``; None when no foot has a point off its frame (a point foot: the
        paper's template)."""
        points = [np.asarray(p, dtype=float) for p in points if len(p)]
        radius = max((float(np.max(np.hypot(p[:, 0], p[:, 1]))) for p in points), default=0.0)
        if not radius > 0.0:
            return None
        half = (max(float(np.max(np.abs(p[:, 0]))) for p in points),
                max(float(np.max(np.abs(p[:, 1]))) for p in points))
        return cls(radius, half)

    def footholds(self, terrain, obstacle_margin: float = 0.0):
        """``terrain`` whose footholds keep the whole sole ``terrain.margin`` [m] from every
        edge, the foot frame ``margin + radius`` from it, and ``obstacle_margin`` [m] more from
        an obstacle (the leg of a foot that lands just past a hurdle leans back over it); on a
        rectangular stone the foot frame ``margin + half`` from its edges, per axis; and on a
        stone a sensed stance's mean CMP anywhere on the sole, :data:`COP_MARGIN` inside its
        contact points (``sole_cop``)."""
        margin = terrain.margin + self.radius
        stone = cop = None
        if self.half is not None:
            inset = terrain.margin + PLACEMENT_MARGIN
            stone = (inset + self.half[0], inset + self.half[1])
            cop = (max(self.half[0] - COP_MARGIN, 0.0), max(self.half[1] - COP_MARGIN, 0.0))
        return terrain.with_margin(margin, margin + obstacle_margin if obstacle_margin else None,
                                   stone, cop)
