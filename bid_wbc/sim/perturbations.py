"""External force schedules: constant forces over time windows (pushes are short windows)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError


@dataclass(frozen=True)
class ForceWindow:
    """A constant world-frame force ``force`` (3,) [N] acting from ``start`` to ``end`` [s]."""

    force: tuple[float, float, float]
    start: float
    end: float

    def __post_init__(self) -> None:
        values = np.asarray(self.force, dtype=float)
        if values.shape != (3,) or not np.all(np.isfinite(values)):
            raise ConfigError("push.force", self.force, "three finite numbers [N]")
        if not (np.isfinite(self.start) and np.isfinite(self.end)) or self.start < 0 \
                or self.end <= self.start:
            raise ConfigError("push.window", f"{self.start}:{self.end}",
                              "finite times with 0 <= start < end [s]")


NO_FORCE = np.zeros(3)
NO_FORCE.flags.writeable = False
"""The mean force of a tick without a push (3,) [N]: one read-only array for every such tick."""


class ForceSchedule:
    """Sum of :class:`ForceWindow` s; gives the exact mean force over a tick."""

    def __init__(self, windows: list[ForceWindow] | tuple[ForceWindow, ...] = ()):
        self.windows = tuple(windows)
        self._forces = np.array([w.force for w in self.windows], dtype=float).reshape(-1, 3)
        # no window overlaps a tick that ends by the first start or begins at the last end
        self._start = min((w.start for w in self.windows), default=math.inf)
        self._end = max((w.end for w in self.windows), default=-math.inf)

    def mean_force(self, t: float, dt: float) -> np.ndarray:
        """Mean external force (3,) [N] over [t, t + dt]: each window weighted by its overlap."""
        if t + dt <= self._start or t >= self._end:  # every overlap below is <= 0
            return NO_FORCE
        total = None
        for window, force in zip(self.windows, self._forces):
            overlap = min(window.end, t + dt) - max(window.start, t)
            if overlap > 0.0:
                if total is None:
                    total = np.zeros(3)
                total += force * (min(overlap, dt) / dt)
        return NO_FORCE if total is None else total

