"""Fault models between the plant and the controller: what a real robot adds to the paper's
perfect loop.

:class:`Faults` holds the levels; every one is off by default, so ``Faults()`` is the paper's
loop.  The fields:

* ``com_pos_noise`` [m], ``com_vel_noise`` [m/s]: standard deviation of white Gaussian noise
  added to each axis of the measured CoM position / velocity, drawn each tick from
  ``numpy.random.default_rng(seed)``;
* ``com_pos_bias`` [m], ``com_vel_bias`` [m/s]: constant (3,) offsets added to the measured CoM
  position / velocity;
* ``delay_ticks``: control delay: the plant applies at tick k the command computed at tick
  k - delay_ticks (the first command before that);
* ``mass_error`` [%]: the plant's mass is the template's times (1 + mass_error / 100);
* ``floor_height`` [m], ``floor_step``: from the ``floor_step``-th touch-down on (1: the first),
  the plant's floor is ``floor_height`` above the floor the template assumes (0 steps: never);
* ``seed``: seeds the noise, so a run with faults is reproducible.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ..errors import ConfigError

MAX_MASS_ERROR = 90.0
"""Largest |mass_error| accepted [%] (the plant's mass stays positive)."""


def _vector(value, name: str) -> tuple[float, float, float]:
    try:
        items = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        raise ConfigError(f"faults.{name}", value, "a list of 3 finite numbers") from None
    if len(items) != 3 or not all(math.isfinite(x) for x in items):
        raise ConfigError(f"faults.{name}", list(value), "a list of 3 finite numbers")
    return items


@dataclass(frozen=True)
class Faults:
    """Fault levels of one run (see the module docstring); every default is "no fault"."""

    com_pos_noise: float = 0.0
    com_vel_noise: float = 0.0
    com_pos_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    com_vel_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    delay_ticks: int = 0
    mass_error: float = 0.0
    floor_height: float = 0.0
    floor_step: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("com_pos_noise", "com_vel_noise"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"faults.{name}", value, "a finite standard deviation >= 0")
        for name in ("com_pos_bias", "com_vel_bias"):
            object.__setattr__(self, name, _vector(getattr(self, name), name))
        for name in ("delay_ticks", "floor_step", "seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ConfigError(f"faults.{name}", value, "an integer >= 0")
        if isinstance(self.mass_error, bool) or not isinstance(self.mass_error, (int, float)) \
                or not (math.isfinite(self.mass_error) and abs(self.mass_error) <= MAX_MASS_ERROR):
            raise ConfigError("faults.mass_error", self.mass_error,
                              f"a percentage from -{MAX_MASS_ERROR:g} to {MAX_MASS_ERROR:g}")
        if isinstance(self.floor_height, bool) or not isinstance(self.floor_height, (int, float)) \
                or not math.isfinite(self.floor_height):
            raise ConfigError("faults.floor_height", self.floor_height, "a finite height [m]")

    @property
    def active(self) -> bool:
        """True when any fault differs from the perfect loop (the seed alone is no fault)."""
        return any(getattr(self, f.name) != getattr(Faults, f.name)
                   for f in fields(self) if f.name != "seed")
