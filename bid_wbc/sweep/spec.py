"""Sweep files (``examples/sweeps/*.toml``): what to run and what to vary.

::

    description = "push map at 1 m/s"
    controller = ["paper", "raibert"]   # one name / path or a list: every point runs for each
                                        # [the shipped controller named after the robot, else paper]
    robot = "point_mass_biped"          # [point_mass_biped]; a multibody robot (rigid_foot feet,
                                        # e.g. biped3d) runs in MuJoCo
    tracker = "projection"              # [projection]: the paper's (29), fast; or "qp", "direct";
                                        # a multibody robot: "qp" only (its default)
    scenario = "fig8_joystick"          # optional base scenario (joystick, initial state, pushes);
                                        # default: a constant joystick (speed, yaw_rate below)

    [run]
    settle_steps = 4       # k: the push onset is measured from the k-th touch-down [4]
    after_push = 2.0       # [s] the run goes on this long after the push ends [2.0]
    # duration = 6.0       # [s] a fixed run length instead (optional)
    max_leg_length = 1.5   # [m] the point mass falls when its leg is longer [1.5]; "none": no limit
                           # (a multibody robot: "none" only, its default)
    time_budget = 60.0     # [s] wall-clock budget of one run [60; --time-budget overrides]

    [fixed]                # any axis held for every run (defaults: no perturbation, 1 m/s)
    speed = 1.0
    push_duration = 0.1

    [axes]                 # the varied axes (see bid_wbc.sweep.axes for names and units)
    push_force = [200.0, 400.0, 600.0]          # grid: a list, or {min, max, count}
    push_angle = {min = 0.0, max = 315.0, count = 8}

    [sample]
    mode = "grid"          # "grid" (every combination) or "random" (count seeded samples;
    count = 1000           # an axis is then {min, max} (uniform) or a list (choices))
    seed = 0               # seeds the random samples and each run's fault noise

    [reference]            # optional: a published result the report draws on the push maps
    push_impulse = 40.0    # [N s] a dashed line at push_force = push_impulse / push_duration
    label = "Wensing and Orin (2013): 40 N s lateral at 3.5 m/s"

Each run gets a run id ``<index>-<controller>`` (``00012-paper``, at least 5 digits): the index
of its point in the grid (canonical axis order, the last axis fastest) or of its random sample.
"""
from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..errors import ConfigError
from ..run import TRACKERS
from ..tomlio import check_keys, finite_float, read_toml, take_table
from .axes import AXES, MODES, Axis, check_value, grid_points, parse_axis, random_points, run_seed

DEFAULT_TIME_BUDGET = 60.0
"""Wall-clock budget of one run [s]: about 100 times a point-mass run of the shipped sweeps."""
MAX_RUNS = 1_000_000
"""Most runs in one sweep (points times controllers)."""


@dataclass(frozen=True)
class RunSettings:
    """How each run of a sweep is set up (``[run]``); times [s], lengths [m]."""

    settle_steps: int = 4
    after_push: float = 2.0
    duration: float | None = None
    max_leg_length: float | None = 1.5
    time_budget: float = DEFAULT_TIME_BUDGET


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep, everything a worker needs (picklable): the controller, the axis
    values (``params``, every axis; speed, yaw_rate and dt None: the base scenario's), the
    noise seed and the run settings."""

    run_id: str
    index: int
    controller: str
    robot: str
    tracker: str
    scenario: str | None
    params: dict
    seed: int
    settings: RunSettings


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file."""

    controllers: tuple[str, ...]
    robot: str = "point_mass_biped"
    tracker: str = "projection"
    scenario: str | None = None
    settings: RunSettings = field(default_factory=RunSettings)
    fixed: dict = field(default_factory=dict)
    axes: tuple[Axis, ...] = ()
    mode: str = "grid"
    count: int = 1
    seed: int = 0
    description: str = ""
    source: str | None = None
    reference: dict = field(default_factory=dict)

    @property
    def axis_names(self) -> list[str]:
        """The varied axes in canonical order (the CSV's parameter columns)."""
        varied = {a.name for a in self.axes}
        return [name for name in AXES if name in varied]

    def points(self) -> list[dict]:
        """Every point: the full set of axis values (defaults, ``[fixed]``, then the varied)."""
        varied = grid_points(list(self.axes)) if self.mode == "grid" else \
            random_points(list(self.axes), self.count, self.seed)
        base = {name: info.default for name, info in AXES.items()}
        if self.scenario is not None:  # the base scenario's own joystick and period stay
            base.update(speed=None, yaw_rate=None, dt=None)
        base.update(self.fixed)
        return [{**base, **point} for point in varied]

    def tasks(self, controllers: tuple[str, ...] | None = None,
              time_budget: float | None = None) -> list[RunTask]:
        """The runs in run-id order (optionally only some controllers, another budget)."""
        settings = self.settings if time_budget is None else \
            RunSettings(**{**asdict(self.settings), "time_budget": time_budget})
        tasks = []
        points = self.points()
        width = max(5, len(str(len(points) - 1)))  # run ids sort as their indices
        for index, point in enumerate(points):
            for controller in controllers or self.controllers:
                tasks.append(RunTask(f"{index:0{width}d}-{controller_label(controller)}", index,
                                     controller, self.robot, self.tracker, self.scenario,
                                     point, run_seed(self.seed, index), settings))
        return sorted(tasks, key=lambda t: t.run_id)

    def to_dict(self) -> dict:
        """The spec as plain data (sweep.json)."""
        return {"description": self.description, "controllers": list(self.controllers),
                "robot": self.robot, "tracker": self.tracker, "scenario": self.scenario,
                "run": asdict(self.settings), "fixed": dict(self.fixed),
                "axes": {a.name: ({"values": list(a.values)} if a.values else
                                  {"min": a.low, "max": a.high}) for a in self.axes},
                "sample": {"mode": self.mode, "count": self.count, "seed": self.seed},
                "source": self.source, "reference": dict(self.reference)}

    def fingerprint(self) -> str:
        """Hash of what determines the rows (not the description, source, reference or time
        budget)."""
        data = self.to_dict()
        for key in ("description", "source", "controllers", "reference"):
            data.pop(key)
        data["run"].pop("time_budget")
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def controller_label(controller: str) -> str:
    """The controller's name in run ids and tables: a path's file stem, else the name."""
    return Path(controller).stem if controller.endswith(".toml") else controller


def _string(data: dict, key: str, default, source: str) -> str | None:
    value = data.get(key, default)
    if value is not None and not (isinstance(value, str) and value):
        raise ConfigError(key, value, "a non-empty string", source)
    return value


def default_controller(robot: str) -> str:
    """The controller of a sweep that names none: the shipped controller named after its robot
    (``biped3d``), else ``paper`` (as ``bid-wbc run`` chooses)."""
    from ..resources import data_dir

    name = Path(robot).parent.name if robot.endswith("robot.toml") else Path(robot).name
    try:
        if name and (data_dir("controllers") / f"{name}.toml").is_file():
            return name
    except (OSError, ValueError):
        pass
    return "paper"


@functools.lru_cache(maxsize=16)
def is_multibody(robot: str) -> bool:
    """Whether ``robot`` (a name or path) has ``rigid_foot`` feet, i.e. runs in MuJoCo with the
    whole-body QP; a robot that does not load is a ConfigError naming ``robot``."""
    if robot == "point_mass_biped":
        return False
    from ..robot import load_robot

    return load_robot(robot).contact_model == "rigid_foot"


def _tracker(data: dict, robot: str, multibody: bool, source: str) -> str:
    """``tracker``: [projection] for the point mass; a multibody robot runs the QP only [qp]."""
    tracker = _string(data, "tracker", "qp" if multibody else "projection", source)
    if tracker not in TRACKERS:
        raise ConfigError("tracker", tracker, f"one of {', '.join(TRACKERS)}", source)
    if multibody and tracker != "qp":
        raise ConfigError("tracker", tracker, f"robot {robot!r} is a multibody robot (rigid_foot "
                          "feet, MuJoCo): it runs with the whole-body QP only, \"qp\" (its "
                          "default: leave tracker out)", source)
    return tracker


def _leg_limit(run: dict, robot: str, multibody: bool, source: str) -> float | None:
    """``run.max_leg_length`` [m]: [1.5] for the point mass, "none" for no limit; a multibody
    robot's legs have their length [none]."""
    leg = run.get("max_leg_length", "none" if multibody else 1.5)
    if leg == "none":
        return None
    if isinstance(leg, str):
        raise ConfigError("run.max_leg_length", leg, 'a length > 0 [m] or "none"', source)
    leg = finite_float(leg, "run.max_leg_length", source, minimum=0.0, strict_min=True)
    if multibody:
        raise ConfigError("run.max_leg_length", leg, f"a point-mass limit; robot {robot!r} is a "
                          "multibody robot whose legs have their length: \"none\" (its default: "
                          "leave max_leg_length out)", source)
    return leg


def _resolved(value: str, base: Path) -> str:
    """A name stays a name; a relative ``.toml`` path is taken relative to the sweep file."""
    path = Path(value)
    if (path.suffix == ".toml" or "/" in value) and not path.is_absolute():
        return str((base / path).resolve())
    return value


def sweep_from_dict(data: dict, source: str, base_dir: Path | None = None) -> SweepSpec:
    """Validate a parsed sweep file (every error a ConfigError naming the field)."""
    base_dir = base_dir or Path(".")
    check_keys(data, {"description", "controller", "robot", "tracker", "scenario", "run", "fixed",
                      "axes", "sample", "reference"}, "sweep", source)
    robot = _resolved(_string(data, "robot", "point_mass_biped", source), base_dir)
    multibody = is_multibody(robot)
    tracker = _tracker(data, robot, multibody, source)
    raw = data.get("controller", default_controller(robot))
    names = raw if isinstance(raw, list) else [raw]
    if not names or not all(isinstance(n, str) and n for n in names):
        raise ConfigError("controller", raw, "a controller name or a list of names", source)
    controllers = tuple(dict.fromkeys(_resolved(n, base_dir) for n in names))
    labels = [controller_label(c) for c in controllers]
    if len(set(labels)) != len(labels):
        raise ConfigError("controller", raw, "controllers need distinct names", source)
    scenario = _string(data, "scenario", None, source)
    scenario = _resolved(scenario, base_dir) if scenario else None
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("description", description, "a string", source)

    run = take_table(data, "run", source, required=False)
    check_keys(run, {"settle_steps", "after_push", "duration", "max_leg_length", "time_budget"},
               "run", source)
    settle = run.get("settle_steps", 4)
    if isinstance(settle, bool) or not isinstance(settle, int) or not 1 <= settle <= 1000:
        raise ConfigError("run.settle_steps", settle, "an integer from 1 to 1000", source)
    after = finite_float(run.get("after_push", 2.0), "run.after_push", source, minimum=0.0)
    duration = run.get("duration")
    if duration is not None:
        duration = finite_float(duration, "run.duration", source, minimum=0.0, strict_min=True)
    leg = _leg_limit(run, robot, multibody, source)
    budget = finite_float(run.get("time_budget", DEFAULT_TIME_BUDGET), "run.time_budget", source,
                          minimum=0.0, strict_min=True)
    settings = RunSettings(settle, after, duration, leg, budget)

    sample = take_table(data, "sample", source, required=False)
    check_keys(sample, {"mode", "count", "seed"}, "sample", source)
    mode = sample.get("mode", "grid")
    if mode not in MODES:
        raise ConfigError("sample.mode", mode, f"one of {', '.join(MODES)}", source)
    count = sample.get("count", 1 if mode == "grid" else None)
    if mode == "random" and (isinstance(count, bool) or not isinstance(count, int)
                             or not 1 <= count <= MAX_RUNS):
        raise ConfigError("sample.count", count, f"an integer from 1 to {MAX_RUNS:,}", source)
    if mode == "grid" and "count" in sample:
        raise ConfigError("sample.count", count, "random mode only (a grid runs every point)",
                          source)
    seed = sample.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError("sample.seed", seed, "an integer >= 0", source)

    fixed_raw = take_table(data, "fixed", source, required=False)
    fixed = {}
    for name, value in fixed_raw.items():
        if name not in AXES:
            raise ConfigError(f"fixed.{name}", value, f"unknown axis; known: {', '.join(AXES)}",
                              source)
        fixed[name] = check_value(name, value, f"fixed.{name}", source)
    axes_raw = take_table(data, "axes", source, required=False)
    axes = tuple(parse_axis(name, value, mode, source) for name, value in axes_raw.items())
    for axis in axes:
        if axis.name in fixed:
            raise ConfigError(f"axes.{axis.name}", fixed[axis.name],
                              "is also in [fixed]: vary it or fix it", source)
    reference = _reference(take_table(data, "reference", source, required=False), source)
    spec = SweepSpec(controllers, robot, tracker, scenario, settings, fixed, axes, mode,
                     count if mode == "random" else 1, seed, description, source, reference)
    points = spec.count if mode == "random" else _grid_size(axes)
    if points * len(controllers) > MAX_RUNS:
        raise ConfigError("axes", f"{points * len(controllers):,} runs",
                          f"at most {MAX_RUNS:,} runs in one sweep", source)
    return spec


def _reference(table: dict, source: str) -> dict:
    """``[reference]``: a published push impulse [N s] and its label, or nothing."""
    if not table:
        return {}
    check_keys(table, {"push_impulse", "label"}, "reference", source)
    impulse = finite_float(table.get("push_impulse"), "reference.push_impulse", source,
                           minimum=0.0, strict_min=True)
    label = table.get("label", "")
    if not isinstance(label, str) or not label:
        raise ConfigError("reference.label", label, "a non-empty string", source)
    return {"push_impulse": impulse, "label": label}


def _grid_size(axes) -> int:
    size = 1
    for axis in axes:
        size *= len(axis.values)
    return size


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file."""
    path = Path(path)
    return sweep_from_dict(read_toml(path), str(path), path.resolve().parent)
