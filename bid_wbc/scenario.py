"""Scenarios: duration, control period, a piecewise joystick schedule, external forces and the
initial state.  Loaded from TOML (``examples/scenarios/*.toml``)::

    description = "accelerate to 2 m/s"
    duration = 12.0                      # [s]
    dt = 0.001                           # control period [s] (optional)

    [joystick]
    interpolation = "linear"             # or "step" (hold each keyframe until the next)
    keyframes = [                        # [t s, vx m/s, vy m/s, yaw rate rad/s]; vx, vy in
        [0.0, 0.0, 0.0, 0.0],            # the heading frame
        [3.0, 2.0, 0.0, 0.0],
    ]

    [[push]]                             # repeatable: constant world force [N] over [start, end)
    force = [0.0, -50.0, 0.0]
    start = 4.0
    end = 8.0

    [initial]                            # optional; default: at rest at the apex height
    com_pos = [0.0, 0.0, 1.1]
    com_vel = [0.0, 0.0, 0.0]

    [faults]                             # optional; the keys and units of
    com_pos_noise = 0.002                # bid_wbc.sim.faults.Faults (every one: no fault)
    com_vel_bias = [0.05, 0.0, 0.0]
    delay_ticks = 2
    mass_error = 10.0                    # [%]
    seed = 1
    [terrain]                            # optional; default: the template's flat floor
    kind = "steps"                       # flat, steps, stones, boxes (bid_wbc.terrain)
    steps = [[1.0, 1.7, 0.1]]            # [x_start m, x_end m, height m]

Ranges: ``dt`` from :data:`MIN_DT` to 0.02 s and at most the duration; joystick speeds
``|vx|, |vy| <=`` :data:`MAX_SPEED` and yaw rates ``|yaw_rate| <=`` :data:`MAX_YAW_RATE`; a push
ends after it starts and starts before the scenario's end.  The number of ticks a run may take
is capped separately (:data:`bid_wbc.validation.MAX_TICKS`).  ``[faults]`` values are checked by
:class:`~bid_wbc.sim.faults.Faults` (noise levels >= 0, biases 3 numbers, integers >= 0 for
``delay_ticks``, ``floor_step`` and ``seed``, ``|mass_error| <= 90`` %).
"""
from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import ConfigError
from .sim.faults import FIELDS as FAULT_FIELDS, Faults
from .sim.perturbations import ForceWindow
from .terrain import Terrain, terrain_from_table
from .tomlio import check_keys, finite_float, number, read_toml, take_table

INTERPOLATIONS = ("linear", "step")
MAX_SPEED = 50.0
"""Largest joystick speed |vx|, |vy| accepted [m/s] (the speed sweep of the reproduction goes to
30 m/s)."""
MAX_YAW_RATE = 10.0
"""Largest joystick yaw rate |yaw_rate| accepted [rad/s]."""
MIN_DT = 1e-6
"""Smallest control period accepted [s]."""
MAX_DT = 0.02
"""Largest control period accepted [s] (the stance lasts 0.15 s)."""


@dataclass(frozen=True)
class JoystickSchedule:
    """Joystick commands over time: keyframes (K, 4) rows [t, vx, vy, yaw_rate]."""

    keyframes: np.ndarray = field(default_factory=lambda: np.zeros((1, 4)))
    interpolation: str = "linear"

    def __post_init__(self) -> None:
        try:
            frames = np.asarray(self.keyframes, dtype=float)
        except (TypeError, ValueError):
            frames = np.zeros((0, 0))
        if frames.ndim != 2 or frames.shape[1] != 4 or frames.shape[0] < 1:
            shown = frames.tolist() if frames.size or frames.ndim else self.keyframes
            raise ConfigError("joystick.keyframes", shown,
                              "a non-empty list of [t, vx, vy, yaw_rate] rows")
        if not np.all(np.isfinite(frames)):
            bad = float(frames[~np.isfinite(frames)][0])
            raise ConfigError("joystick.keyframes", bad, "every command must be finite")
        if np.any(np.diff(frames[:, 0]) <= 0):
            raise ConfigError("joystick.keyframes", frames[:, 0].tolist(), "times must increase")
        for column, name, limit, unit in ((1, "vx", MAX_SPEED, "m/s"), (2, "vy", MAX_SPEED, "m/s"),
                                          (3, "yaw_rate", MAX_YAW_RATE, "rad/s")):
            values = frames[:, column]
            if np.any(np.abs(values) > limit):
                bad = float(values[np.argmax(np.abs(values))])
                raise ConfigError(f"joystick.keyframes {name}", bad,
                                  f"|{name}| must be <= {limit:g} {unit}")
        if self.interpolation not in INTERPOLATIONS:
            raise ConfigError("joystick.interpolation", self.interpolation,
                              f"one of {', '.join(INTERPOLATIONS)}")
        object.__setattr__(self, "keyframes", frames)
        object.__setattr__(self, "_times", frames[:, 0].tolist())
        object.__setattr__(self, "_rows", [tuple(row) for row in frames[:, 1:].tolist()])

    @classmethod
    def constant(cls, vx: float, vy: float, yaw_rate: float) -> "JoystickSchedule":
        """The same command for the whole run."""
        for name, value, limit in (("speed.vx", vx, MAX_SPEED), ("speed.vy", vy, MAX_SPEED),
                                   ("yaw_rate", yaw_rate, MAX_YAW_RATE)):
            finite_float(value, name, minimum=-limit, maximum=limit)
        return cls(np.array([[0.0, vx, vy, yaw_rate]]), "step")

    def overridden(self, speed: tuple[float, float] | None = None,
                   yaw_rate: float | None = None) -> "JoystickSchedule":
        """This schedule with its speed columns (vx, vy) and/or its yaw-rate column replaced by
        constants, the other columns and the keyframe times kept."""
        frames = self.keyframes.copy()
        if speed is not None:
            for name, value in zip(("speed.vx", "speed.vy"), speed):
                finite_float(value, name, minimum=-MAX_SPEED, maximum=MAX_SPEED)
            frames[:, 1:3] = speed
        if yaw_rate is not None:
            finite_float(yaw_rate, "yaw_rate", minimum=-MAX_YAW_RATE, maximum=MAX_YAW_RATE)
            frames[:, 3] = yaw_rate
        return JoystickSchedule(frames, self.interpolation)

    def at(self, t: float) -> tuple[float, float, float]:
        """Command (vx, vy, yaw_rate) at time ``t`` [s]."""
        times, frames = self._times, self._rows
        i = bisect_right(times, t) - 1
        if i < 0:
            return frames[0]
        if self.interpolation == "step" or i + 1 >= len(frames):
            return frames[i]
        w = (t - times[i]) / (times[i + 1] - times[i])
        a, b = frames[i], frames[i + 1]
        return (a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]))


@dataclass(frozen=True)
class Scenario:
    """What a run does: ``duration`` [s], ``dt`` [s], joystick, pushes, initial CoM state, the
    fault models between plant and controller (``faults``, none by default) and the
    ``terrain`` (None: the template's flat floor)."""

    duration: float = 12.0
    dt: float = 0.001
    joystick: JoystickSchedule = field(default_factory=JoystickSchedule)
    pushes: tuple[ForceWindow, ...] = ()
    com_pos: tuple[float, float, float] | None = None
    com_vel: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = "scenario"
    description: str = ""
    faults: Faults = field(default_factory=Faults)
    terrain: Terrain | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.faults, Faults):
            raise ConfigError("faults", self.faults, "a bid_wbc.sim.faults.Faults")
        finite_float(self.duration, "duration", minimum=0.0, strict_min=True)
        finite_float(self.dt, "dt", minimum=0.0, strict_min=True)
        if self.dt > self.duration:
            raise ConfigError("dt", self.dt, f"must be <= duration = {self.duration:g} s")
        if self.dt > MAX_DT:
            raise ConfigError("dt", self.dt, f"must be <= {MAX_DT:g} s (the stance lasts 0.15 s)")
        if self.dt < MIN_DT:
            raise ConfigError("dt", self.dt, f"must be >= {MIN_DT:g} s")
        for name in ("com_pos", "com_vel"):
            value = getattr(self, name)
            if value is not None:
                arr = np.asarray(value, dtype=float)
                if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                    raise ConfigError(f"initial.{name}", value, "three finite numbers")

    def with_overrides(self, **changes) -> "Scenario":
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)

    @property
    def n_ticks(self) -> int:
        """Number of control ticks of a run: round(duration / dt)."""
        return int(round(self.duration / self.dt))


def check_push_windows(pushes, duration: float, field_name: str = "push",
                       source: str | None = None) -> None:
    """Each push must end after it starts and start before the run ends (``duration`` [s]);
    a window entirely after the run would never act."""
    for i, push in enumerate(pushes):
        if push.start >= duration:
            raise ConfigError(f"{field_name}[{i}].start", push.start,
                              f"must be < the duration {duration:g} s (the push would never act)",
                              source)


def _vector3(value, field_name: str, source: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise ConfigError(field_name, value, "three numbers", source)
    return tuple(finite_float(v, field_name, source) for v in value)  # type: ignore[return-value]


def scenario_from_dict(data: dict, source: str, name: str = "scenario") -> Scenario:
    """Validate a parsed scenario TOML document."""
    check_keys(data, {"description", "duration", "dt", "joystick", "push", "initial", "faults",
                      "terrain"},
               "scenario", source)
    duration = number(data, "duration", "", source, minimum=0.0, strict_min=True)
    dt = number(data, "dt", "", source, default=0.001, minimum=0.0, strict_min=True)
    joy = take_table(data, "joystick", source, required=False)
    check_keys(joy, {"interpolation", "keyframes"}, "joystick", source)
    frames = joy.get("keyframes", [[0.0, 0.0, 0.0, 0.0]])
    if not isinstance(frames, list) or not all(isinstance(r, list) and len(r) == 4 for r in frames):
        raise ConfigError("joystick.keyframes", frames, "a list of [t, vx, vy, yaw_rate] rows", source)
    rows = [[finite_float(v, "joystick.keyframes", source) for v in row] for row in frames]
    try:
        joystick = JoystickSchedule(np.array(rows), joy.get("interpolation", "linear"))
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.value, exc.allowed, source) from None
    pushes = []
    push_list = data.get("push", [])
    if not isinstance(push_list, list):
        raise ConfigError("push", push_list, "an array of tables [[push]]", source)
    for i, push in enumerate(push_list):
        if not isinstance(push, dict):
            raise ConfigError(f"push[{i}]", push, "a table with force, start, end", source)
        check_keys(push, {"force", "start", "end"}, f"push[{i}]", source)
        if "force" not in push:
            raise ConfigError(f"push[{i}].force", None, "required value is missing", source)
        force = _vector3(push["force"], f"push[{i}].force", source)
        start = number(push, "start", f"push[{i}]", source, minimum=0.0)
        end = number(push, "end", f"push[{i}]", source, minimum=0.0)
        if end <= start:
            raise ConfigError(f"push[{i}].end", end, f"must be > start = {start:g} s", source)
        pushes.append(ForceWindow(force, start, end))
    check_push_windows(pushes, duration, "push", source)
    initial = take_table(data, "initial", source, required=False)
    check_keys(initial, {"com_pos", "com_vel"}, "initial", source)
    com_pos = _vector3(initial["com_pos"], "initial.com_pos", source) if "com_pos" in initial else None
    com_vel = _vector3(initial["com_vel"], "initial.com_vel", source) if "com_vel" in initial \
        else (0.0, 0.0, 0.0)
    terrain = terrain_from_table(data["terrain"], source) if "terrain" in data else None
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("description", description, "must be a string", source)
    faults = faults_from_table(take_table(data, "faults", source, required=False), source)
    try:
        return Scenario(duration=duration, dt=dt, joystick=joystick, pushes=tuple(pushes),
                        com_pos=com_pos, com_vel=com_vel, name=name, description=description,
                        faults=faults, terrain=terrain)
    except ConfigError as exc:
        if exc.source:
            raise
        raise ConfigError(exc.field, exc.value, exc.allowed, source) from None


def faults_from_table(table: dict, source: str | None = None) -> Faults:
    """The ``[faults]`` table of a scenario (keys: the :class:`Faults` field names) as Faults;
    an unknown key or a bad value is a ConfigError naming ``faults.<key>`` and the file."""
    check_keys(table, set(FAULT_FIELDS), "faults", source)
    try:
        return Faults(**table)
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.value, exc.allowed, source) from None


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario by shipped name (``default``, ``fig7``...) or by path to a TOML file."""
    from .resources import resolve

    path = resolve("scenarios", name_or_path)
    return scenario_from_dict(read_toml(path), str(path), name=path.stem)
