"""The plant's ground: the scenario's terrain, and the unexpected floor change of a fault.

The template plans on the terrain it is given; the plant's feet land on :class:`PlantGround`.
Without a fault both are the same.  With ``Faults.floor_height`` and ``Faults.floor_step``
(:mod:`bid_wbc.sim.faults`) the plant's ground is the terrain raised by ``floor_height`` [m]
from the ``floor_step``-th touch-down on (that touch-down already lands on the changed floor;
the stance foot standing when it changes stays where it stands).
"""
from __future__ import annotations


class PlantGround:
    """Ground height under a foot for the plant; counts the plant's touch-downs."""

    def __init__(self, terrain, floor_height: float = 0.0, floor_step: int = 0):
        self.terrain = terrain
        self.changed = terrain.offset(floor_height) if floor_step >= 1 else terrain
        self.floor_step = int(floor_step)
        self.touchdowns = 0

    @property
    def current(self):
        """The terrain the next foot lands on."""
        if self.floor_step >= 1 and self.touchdowns >= self.floor_step - 1:
            return self.changed
        return self.terrain

    def height(self, x: float, y: float) -> float:
        """Ground height z [m] under (x, y) now."""
        return self.current.height(x, y)

    def touched_down(self) -> None:
        """Count one touch-down (called once the new stance foot stands)."""
        self.touchdowns += 1
