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

How a run applies them (:mod:`bid_wbc.assembly`; the loop has no fault branch): the
estimator is wrapped in :class:`bid_wbc.estimation.NoisyEstimator` (the template and the
tracker see the corrupted CoM state, logged as ``com_pos_meas``, ``com_vel_meas`` in runs with a
fault; the log's ``com_pos``, ``com_vel`` stay true), the plant in :class:`DelayedPlant`, and
the plant is built with the mass error and the moving floor.  Each tick draws six standard normals
(position x, y, z, then velocity x, y, z) when a noise level is > 0, and scales them by the
levels (so runs with the same seed and different levels share one noise sequence).  The
floor change moves the point-mass plant's ground (:class:`bid_wbc.sim.ground.PlantGround`) and
MuJoCo's (:mod:`bid_wbc.sim.mujoco_floor`; not Drake's); the template is not told (a multibody
robot's plans on the ground its feet sense, :mod:`bid_wbc.sensed_ground`).

Runtime pieces: :class:`MeasurementError` (the per-tick CoM offsets), :class:`DelayLine`
(the command queue) and :class:`DelayedPlant`; :func:`merge` (a scenario's faults overridden by
a run's).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields, replace

import numpy as np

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


FIELDS = tuple(f.name for f in fields(Faults))
"""The field names of :class:`Faults` (the keys of a scenario's ``[faults]`` table)."""


def merge(base: Faults, override: Faults) -> Faults:
    """``base`` with every field of ``override`` that is not the default ("no fault", seed 0)
    replacing it: a scenario's faults overridden by a run's."""
    changes = {name: getattr(override, name) for name in FIELDS
               if getattr(override, name) != getattr(Faults, name)}
    return replace(base, **changes) if changes else base


class MeasurementError:
    """The error on the measured CoM state, tick by tick: bias plus white Gaussian noise.

    :meth:`offsets` returns the position [m] and velocity [m/s] offsets (3,) of one tick; the
    noise comes from ``numpy.random.default_rng(faults.seed)``, six standard normals a tick
    (none when both noise levels are 0).
    """

    def __init__(self, faults: Faults):
        self.pos_bias = np.array(faults.com_pos_bias, dtype=float)
        self.vel_bias = np.array(faults.com_vel_bias, dtype=float)
        self.pos_std = float(faults.com_pos_noise)
        self.vel_std = float(faults.com_vel_noise)
        self.noisy = self.pos_std > 0.0 or self.vel_std > 0.0
        self.rng = np.random.default_rng(faults.seed)

    def offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """(position offset [m], velocity offset [m/s]) of this tick, new arrays."""
        if not self.noisy:
            return self.pos_bias.copy(), self.vel_bias.copy()
        normal = self.rng.standard_normal(6)
        return (self.pos_bias + self.pos_std * normal[:3],
                self.vel_bias + self.vel_std * normal[3:])


class DelayLine:
    """Control delay of ``ticks`` ticks: :meth:`push` takes the command computed this tick and
    returns the one the plant applies, computed ``ticks`` ticks earlier (the first command
    until there is one that old).  The pushed commands must not be changed afterwards.

    ``horizon``: the number of ticks of the run, when known; a command that would be applied
    at or after it is not kept (a delay longer than the run holds only the first command).
    """

    def __init__(self, ticks: int, horizon: int | None = None):
        if isinstance(ticks, bool) or not isinstance(ticks, int) or ticks < 0:
            raise ConfigError("faults.delay_ticks", ticks, "an integer >= 0")
        self.ticks = ticks
        self._horizon = horizon
        self._pending: deque = deque()
        self._first = None
        self._count = 0

    def push(self, command):
        """Queue ``command``; return the command to apply now."""
        k = self._count
        self._count += 1
        if k == 0:
            self._first = command
        if self._horizon is None or k + self.ticks < self._horizon:
            self._pending.append(command)  # applied at tick k + ticks
        if k < self.ticks:
            return self._first
        return self._pending.popleft()


class DelayedPlant:
    """A fault model around a plant: it applies each command ``delay.ticks`` ticks late
    (:class:`DelayLine`); everything else is the plant's own."""

    def __init__(self, plant, delay: DelayLine):
        self.plant = plant
        self.delay = delay

    def step(self, command, f_ext: np.ndarray) -> None:
        self.plant.step(self.delay.push(command), f_ext)

    def __getattr__(self, name):
        return getattr(self.plant, name)
