"""The quantities a sweep can vary ("axes"), their units and ranges, and how a sweep's axes
become the list of runs (a full grid, or N seeded random samples).

Every axis has a default ("no perturbation"); a sweep sets it for all runs in ``[fixed]`` or
varies it in ``[axes]``:

=================  ======  ===========================================================
axis               unit    meaning
=================  ======  ===========================================================
push_force         N       magnitude of the push (0: no push)
push_angle         deg     direction in the horizontal plane, world frame, from +x
                           counter-clockwise (0 forward, 90 left, 180 back, 270 right)
push_elevation     deg     angle of the force above the horizontal plane (-90: down)
push_phase         1       onset in the gait cycle: ``t_TD(k) + push_phase * stride``
                           (see :mod:`bid_wbc.sweep.runner`)
push_duration      s       how long the constant push acts
speed              m/s     joystick forward speed vx (heading frame)
yaw_rate           rad/s   joystick yaw rate
mass_error         %       plant mass = controller mass * (1 + mass_error / 100)
com_pos_noise      m       std of the CoM position measurement noise (each axis, each tick)
com_vel_noise      m/s     std of the CoM velocity measurement noise
delay_ticks        ticks   control delay
floor_height       m       unexpected floor height change (+ up) ...
floor_step         1       ... from this touch-down on (1: the first; 0: never)
dt                 s       control period
=================  ======  ===========================================================

The fault axes (``mass_error`` to ``floor_step``) are the fields of
:class:`bid_wbc.sim.faults.Faults`.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..scenario import MAX_DT, MAX_SPEED, MAX_YAW_RATE, MIN_DT
from ..sim.faults import MAX_MASS_ERROR


@dataclass(frozen=True)
class AxisInfo:
    """One sweepable quantity: unit, default, allowed closed range, integer or float."""

    name: str
    unit: str
    default: float
    minimum: float
    maximum: float
    integer: bool = False
    doc: str = ""


AXES: dict[str, AxisInfo] = {a.name: a for a in (
    AxisInfo("push_force", "N", 0.0, 0.0, 1e6, doc="push magnitude"),
    AxisInfo("push_angle", "deg", 0.0, -720.0, 720.0, doc="horizontal direction from +x, CCW"),
    AxisInfo("push_elevation", "deg", 0.0, -90.0, 90.0, doc="angle above the horizontal"),
    AxisInfo("push_phase", "1", 0.0, 0.0, 10.0, doc="onset: t_TD(k) + phase * stride"),
    AxisInfo("push_duration", "s", 0.1, 1e-6, 60.0, doc="push length"),
    AxisInfo("speed", "m/s", 1.0, -MAX_SPEED, MAX_SPEED, doc="joystick forward speed"),
    AxisInfo("yaw_rate", "rad/s", 0.0, -MAX_YAW_RATE, MAX_YAW_RATE, doc="joystick yaw rate"),
    AxisInfo("mass_error", "%", 0.0, -MAX_MASS_ERROR, MAX_MASS_ERROR, doc="plant vs controller mass"),
    AxisInfo("com_pos_noise", "m", 0.0, 0.0, 10.0, doc="CoM position noise std"),
    AxisInfo("com_vel_noise", "m/s", 0.0, 0.0, 100.0, doc="CoM velocity noise std"),
    AxisInfo("delay_ticks", "ticks", 0, 0, 1000, integer=True, doc="control delay"),
    AxisInfo("floor_height", "m", 0.0, -10.0, 10.0, doc="floor change (+ up)"),
    AxisInfo("floor_step", "1", 0, 0, 10_000, integer=True, doc="touch-down of the floor change"),
    AxisInfo("dt", "s", 0.001, MIN_DT, MAX_DT, doc="control period"),
)}
FAULT_AXES = ("mass_error", "com_pos_noise", "com_vel_noise", "delay_ticks", "floor_height",
              "floor_step")
PUSH_AXES = ("push_force", "push_angle", "push_elevation", "push_phase", "push_duration")
MODES = ("grid", "random")


def check_value(name: str, value, field: str, source: str | None):
    """``value`` of axis ``name`` as int or float, within the axis range (ConfigError naming
    ``field`` otherwise)."""
    info = AXES[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field, value, f"a number [{info.unit}]", source)
    if info.integer and (not float(value).is_integer()):
        raise ConfigError(field, value, "an integer", source)
    if not math.isfinite(value) or not info.minimum <= value <= info.maximum:
        raise ConfigError(field, value, f"from {info.minimum:g} to {info.maximum:g} {info.unit}",
                          source)
    return int(value) if info.integer else float(value)


@dataclass(frozen=True)
class Axis:
    """A varied axis: ``values`` (grid values or random choices) or a uniform range
    ``low``..``high`` (random mode; integers inclusive)."""

    name: str
    values: tuple = ()
    low: float | None = None
    high: float | None = None

    def sample(self, rng: np.random.Generator, count: int) -> list:
        """``count`` random values: uniform over the choices, or over [low, high)."""
        info = AXES[self.name]
        if self.values:
            picks = rng.integers(0, len(self.values), size=count)
            return [self.values[i] for i in picks]
        if info.integer:
            return [int(v) for v in rng.integers(int(self.low), int(self.high) + 1, size=count)]
        return [float(v) for v in rng.uniform(self.low, self.high, size=count)]


def parse_axis(name: str, raw, mode: str, source: str | None) -> Axis:
    """An ``[axes]`` entry: a list of values, ``{min, max, count}`` (grid: evenly spaced) or
    ``{min, max}`` (random: uniform)."""
    field = f"axes.{name}"
    if name not in AXES:
        raise ConfigError(field, raw, f"unknown axis; known: {', '.join(AXES)}", source)
    if isinstance(raw, list):
        if not raw:
            raise ConfigError(field, raw, "a non-empty list of values", source)
        values = tuple(check_value(name, v, field, source) for v in raw)
        return Axis(name, values)
    if not isinstance(raw, dict):
        raise ConfigError(field, raw, "a list of values or a table {min, max[, count]}", source)
    keys = {"min", "max", "count"} if mode == "grid" else {"min", "max"}
    unknown = sorted(set(raw) - keys)
    if unknown or "min" not in raw or "max" not in raw:
        shape = "{min, max, count}" if mode == "grid" else "{min, max}"
        raise ConfigError(f"{field}.{unknown[0]}" if unknown else field, raw,
                          f"a {mode} range is {shape}", source)
    low = check_value(name, raw["min"], f"{field}.min", source)
    high = check_value(name, raw["max"], f"{field}.max", source)
    if high < low:
        raise ConfigError(f"{field}.max", high, f"must be >= min = {low:g}", source)
    if mode == "random":
        return Axis(name, (), low, high)
    count = raw.get("count")
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 10_000:
        raise ConfigError(f"{field}.count", count, "an integer from 1 to 10000", source)
    grid = np.linspace(low, high, count)
    values = tuple(int(round(v)) for v in grid) if AXES[name].integer else \
        tuple(float(v) for v in grid)
    return Axis(name, tuple(dict.fromkeys(values)))


def grid_points(axes: list[Axis]) -> list[dict]:
    """Every combination of the axes' values, the last axis (canonical order) varying fastest."""
    ordered = [a for name in AXES for a in axes if a.name == name]
    return [dict(zip((a.name for a in ordered), combo))
            for combo in itertools.product(*(a.values for a in ordered))]


def random_points(axes: list[Axis], count: int, seed: int) -> list[dict]:
    """``count`` samples from ``numpy.random.default_rng(seed)``: each axis, in canonical order,
    draws its ``count`` values in turn (so a sample does not depend on the engine or on which
    runs are already done)."""
    rng = np.random.default_rng(seed)
    columns = {}
    for name in AXES:
        for axis in axes:
            if axis.name == name:
                columns[name] = axis.sample(rng, count)
    return [{name: values[i] for name, values in columns.items()} for i in range(count)]


def run_seed(seed: int, index: int) -> int:
    """The fault-noise seed of sample ``index`` (the same for every controller): a 32-bit
    number from ``numpy.random.SeedSequence([seed, index])``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])
