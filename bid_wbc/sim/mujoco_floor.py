"""The unexpected floor change (``Faults.floor_height``, ``floor_step``) in MuJoCo.

The point mass moves its ground under its massless feet (:class:`bid_wbc.sim.ground.
PlantGround`); a MuJoCo foot has a body, and a floor that jumps up under a swing foot lower than
the jump would swallow it.  So the MuJoCo model has both floors (:func:`add_changed_floor`): the
scenario's ground (the floor plane and the terrain's solids, collision bit :data:`OLD_FLOOR`)
and the same ground ``floor_height`` [m] higher (negative: lower; bit :data:`NEW_FLOOR`).  Every
foot collides with the old one at first.  :class:`FloorChange` counts the plant's touch-downs
(the first contact of a foot after a flight of at least :data:`MIN_FLIGHT` s with no foot on the
ground) on the same :class:`PlantGround` as the point mass; from the ``floor_step - 1``-th on, a
foot moves to the new ground the first tick it is off the ground and its lowest point is at
least :data:`CLEARANCE` above the new ground under it: the foot that stands on the old floor
stays there until it lifts off, the swing foot lands on the new floor at touch-down
``floor_step`` (as on the point mass), provided it swings higher than a raised floor before it
comes down (a 0.10 m rise with biped3d's 0.12 m swing: it does).  Nothing of this reaches the
controller: it senses the contacts where the feet meet the ground.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np

OLD_FLOOR = 1
"""Collision bit (``contype`` of a foot, ``conaffinity`` of the ground) of the scenario's ground."""
NEW_FLOOR = 2
"""Collision bit of the changed ground."""
MIN_FLIGHT = 0.03
"""A contact counts as a touch-down after at least this long with no foot on the ground [s]
(the flicker of a lifting foot does not)."""
CLEARANCE = 0.001
"""A foot moves to the new ground once its lowest point is this far above it [m]."""
CHANGED_PREFIX = "changed_"
"""Name prefix of the changed ground's geoms (``changed_floor``, ``changed_terrain_<i>``)."""


def add_changed_floor(spec: mujoco.MjSpec, terrain, floor_height: float, ground: dict,
                      add_terrain) -> None:
    """Add the changed ground to ``spec``: ``terrain`` (a :class:`bid_wbc.terrain.Terrain`,
    None: the flat floor at 0) raised by ``floor_height`` [m], as a plane and ``add_terrain``'s
    solids with the floor's ``ground`` contact settings and collision bit :data:`NEW_FLOOR`
    (drawn translucent)."""
    from ..terrain import flat

    changed = (flat(0.0) if terrain is None else terrain).offset(floor_height)
    contact = dict(ground, conaffinity=NEW_FLOOR)
    spec.worldbody.add_geom(name=CHANGED_PREFIX + "floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                            size=[0.0, 0.0, 0.05], pos=[0.0, 0.0, changed.floor],
                            rgba=[0.75, 0.8, 0.9, 0.3], **contact)
    if not changed.is_flat:
        add_terrain(spec, changed, contact, prefix=CHANGED_PREFIX + "terrain_")


class FloorChange:
    """Moves each foot of a MuJoCo model from the old ground to the changed one (module
    docstring).

    Args:
        model: the ``mujoco.MjModel`` with both grounds.
        foot_geoms: per foot (left, right) the indices of its collision geoms.
        ground: the :class:`~bid_wbc.sim.ground.PlantGround` that counts the touch-downs and
            gives the changed ground's height (``ground.changed.height(x, y)`` [m]).

    Attributes:
        moved: (2,) bool, the feet on the new ground; ``move_times``: (2,) when they moved [s]
            (nan: not yet).
    """

    def __init__(self, model: mujoco.MjModel, foot_geoms, ground):
        self.model = model
        self.foot_geoms = [np.asarray(g, dtype=np.intp) for g in foot_geoms]
        for geoms in self.foot_geoms:  # MuJoCo's broad phase filters by the bodies' bits first
            model.body_contype[model.geom_bodyid[geoms]] |= OLD_FLOOR | NEW_FLOOR
        self.ground = ground
        self._aabb = model.geom_aabb.reshape(-1, 6)
        self.reset(np.zeros(2, dtype=bool), 0.0)

    def reset(self, contact: np.ndarray, time: float) -> None:
        """Every foot back on the old ground, no touch-down counted; ``contact`` (2,) the feet
        touching at ``time`` [s] (a robot that starts standing has not touched down)."""
        for geoms in self.foot_geoms:
            self.model.geom_contype[geoms] = OLD_FLOOR
        self.ground.touchdowns = 0
        self.moved = np.zeros(2, dtype=bool)
        self.move_times = np.full(2, math.nan)
        self._air_since = None if np.any(contact) else -math.inf  # flight start [s]

    def update(self, data: mujoco.MjData, contact: np.ndarray) -> None:
        """After a control period: count a touch-down, move the feet that may move now.
        ``contact`` (2,) bool: the feet touching the ground in the last step."""
        touching = bool(contact[0] or contact[1])
        if touching:
            if self._air_since is not None and data.time - self._air_since >= MIN_FLIGHT:
                self.ground.touched_down()
            self._air_since = None
        elif self._air_since is None:
            self._air_since = data.time
        if self.moved.all() or self.ground.current is not self.ground.changed:
            return
        for leg in (0, 1):
            if not self.moved[leg] and not contact[leg] and self._clear(data, leg):
                self.model.geom_contype[self.foot_geoms[leg]] = NEW_FLOOR
                self.moved[leg] = True
                self.move_times[leg] = data.time

    def _clear(self, data: mujoco.MjData, leg: int) -> bool:
        """Every collision geom of foot ``leg`` at least :data:`CLEARANCE` above the new
        ground under it (its bounding box's lowest corner)."""
        changed = self.ground.changed
        for g in self.foot_geoms[leg]:
            row = data.geom_xmat[g].reshape(3, 3)[2]
            centre, half = self._aabb[g, :3], self._aabb[g, 3:]
            low = data.geom_xpos[g, 2] + row @ centre - np.abs(row) @ half
            x, y = data.geom_xpos[g, 0], data.geom_xpos[g, 1]
            if low < changed.height(float(x), float(y)) + CLEARANCE:
                return False
        return True
