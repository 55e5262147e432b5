"""The closed loop: plant -> estimator -> template -> tracker -> log -> plant, for every robot.

>>> from bid_wbc.run import simulate, RunOptions
>>> result = simulate("paper", scenario, RunOptions(tracker="projection"))
>>> result.summary["status"], result.log["com_pos"].shape
"""
from __future__ import annotations

import functools
import json
import math
from dataclasses import asdict, dataclass, field, replace
from importlib import metadata
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np

from .assembly import build_run
from .config import GAITS, ControllerConfig, load_controller
from .errors import BidError, ConfigError, NoPlanError
from .floats import floats
from .log import save_log
from .log_writer import LogWriter
from .scenario import Scenario, load_scenario
from .sim import ForceSchedule
from .sim.faults import Faults, merge
from .template import Joystick
from .validation import MAX_TICKS, check_max_ticks, check_run

TRACKERS = ("qp", "projection", "direct")
ENGINES = ("mujoco", "drake")
"""The simulators of a multibody robot (``RunOptions.engine``)."""


@dataclass(frozen=True)
class RunOptions:
    """How the loop runs.

    ``tracker``: "qp" (whole-body QP, default), "projection" (29) or "direct" (no projection);
    ``robot``: robot description (a robot with ``rigid_foot`` feet runs in MuJoCo, or Drake);
    ``engine``: the simulator of a multibody robot, "mujoco" (default) or "drake" (the
    ``drake`` extra; :mod:`bid_wbc.sim.drake_plant`);
    ``max_leg_length`` [m]: optional leg-length limit of the point mass (None: unlimited, as in
    the paper); ``record_plan``: log the planned CoM path (``com_plan``) for viewers;
    ``strict_qp``: raise instead of using the QP fallback; ``gait``: overrides the
    controller's ``template.gait`` ("alternating" or "two_feet"); ``max_ticks``: the largest
    run accepted, round(duration / dt) ticks (:data:`bid_wbc.validation.MAX_TICKS`);
    ``faults``: the fault models between plant and controller (:class:`bid_wbc.sim.faults.Faults`,
    none by default); each of its fields that is not the default overrides the scenario's
    ``faults`` (:func:`run_faults`).
    """

    tracker: str = "qp"
    robot: str = "point_mass_biped"
    max_leg_length: float | None = None
    record_plan: bool = False
    strict_qp: bool = False
    gait: str | None = None
    max_ticks: int = MAX_TICKS
    faults: Faults = field(default_factory=Faults)
    engine: str = "mujoco"

    def __post_init__(self) -> None:
        check_max_ticks(self.max_ticks)
        if self.engine not in ENGINES:
            raise ConfigError("engine", self.engine, f"one of {', '.join(ENGINES)}")
        if not isinstance(self.faults, Faults):
            raise ConfigError("faults", self.faults, "a bid_wbc.sim.faults.Faults")
        if self.tracker not in TRACKERS:
            raise ConfigError("tracker", self.tracker, f"one of {', '.join(TRACKERS)}")
        if self.gait is not None and self.gait not in GAITS:
            raise ConfigError("gait", self.gait, f"one of {', '.join(GAITS)}")
        if self.max_leg_length is not None and not (math.isfinite(self.max_leg_length)
                                                    and self.max_leg_length > 0):
            raise ConfigError("max_leg_length", self.max_leg_length, "must be > 0 [m]")


@dataclass
class RunResult:
    """The log (dict of arrays, see :mod:`bid_wbc.log`) and the summary of one run.

    ``error`` holds the exception that ended a fallen run (e.g. a
    :class:`bid_wbc.wbc.NoSolutionFound` in strict mode, which carries the QP problem).
    """

    log: dict[str, np.ndarray]
    summary: dict = field(default_factory=dict)
    error: BaseException | None = None

    def save(self, out_dir: str | Path, stage: Callable | None = None) -> Path:
        """Write ``out_dir/log.npz`` and ``out_dir/summary.json`` (strict JSON).

        ``stage(path, write)``: how to write a file (e.g.
        :meth:`bid_wbc.validation.Outputs.stage`, which writes beside ``path`` and renames on
        commit); default: now, the log atomically (:func:`bid_wbc.log.save_log`)."""
        out = Path(out_dir)
        text = json.dumps(self.summary, indent=2, allow_nan=False) + "\n"
        if stage is None:
            out.mkdir(parents=True, exist_ok=True)
            save_log(self.log, out / "log.npz")
            (out / "summary.json").write_text(text)
        else:
            stage(out / "log.npz", lambda handle: np.savez_compressed(handle, **self.log))
            stage(out / "summary.json", lambda handle: handle.write(text.encode()))
        return out


def run_faults(scenario: Scenario, options: RunOptions) -> Faults:
    """The faults of a run: the scenario's, each field that ``options.faults`` sets (not the
    default) replaced by the options' value."""
    return merge(scenario.faults, options.faults)


class RunEnd(NamedTuple):
    """How the loop ended: "ok" or "fell", the reason, the exception (a fall by
    :class:`~bid_wbc.errors.BidError`), the fall's time [s], the stances begun and the longest
    stance leg [m]."""

    status: str
    reason: str
    error: BaseException | None
    fall_time: float | None
    steps: int
    max_leg_length: float


def leg_length(state, command, feet: np.ndarray) -> float:
    """Distance from the true CoM to the stance foot (two feet: their middle) [m]."""
    if len(command.stance_legs) == 1:
        foot = feet[command.stance_leg]
    else:  # feet.mean(axis=0) of the two rows: their sum over 2.0, entry by entry
        (ax, ay, az), (bx, by, bz) = feet.tolist()
        foot = np.array(((ax + bx) / 2.0, (ay + by) / 2.0, (az + bz) / 2.0))
    d = state.true_com_pos - foot
    return math.sqrt(d.dot(d))  # ndarray.dot: np.dot's BLAS product, without its dispatch


_FLOAT64 = np.dtype(np.float64)


def non_finite(command, output) -> bool:
    """Whether a tick's commands hold a non-finite force, torque or foot target."""
    fx, fy, fz = floats(output.f_contact)  # the same sum as of numpy's scalars
    targets = command.foot_targets
    if type(targets) is np.ndarray and targets.dtype is _FLOAT64 and targets.shape == (2, 3):
        # targets.sum() of six float64 entries: numpy adds them in order, from the first
        (a, b, c), (d, e, f) = targets.tolist()
        total = fx + fy + fz + (a + b + c + d + e + f)
    else:
        total = fx + fy + fz + targets.sum()
    if output.tau.size:  # the point mass has no torques (their sum, 0.0, changes nothing)
        total += output.tau.sum()
    return not math.isfinite(total)


def run_loop(parts, scenario: Scenario, writer: LogWriter, max_leg_length: float | None,
             on_tick: Callable | None = None) -> RunEnd:
    """The closed loop over ``scenario``'s ticks: measure -> estimate -> template -> tracker
    -> log -> plant step -> fall check.  A fall ends it (see :func:`simulate`)."""
    plant, estimator, template, tracker = parts.plant, parts.estimator, parts.template, \
        parts.tracker
    joystick, schedule = template.joystick, scenario.joystick
    pushes, dt = ForceSchedule(scenario.pushes), scenario.dt
    steps, max_leg = 0, 0.0
    # the parts' methods, looked up once (the loop runs them every tick)
    command_at, joystick_command, integrate = schedule.at, joystick.command, joystick.integrate
    estimate, plan, track = estimator.estimate, template.step, tracker.command
    mean_force, before_step, after_step = pushes.mean_force, writer.before_step, writer.after_step
    step, measure, fell_why = plant.step, plant.measure, plant.fell
    isfinite = math.isfinite
    measured = measure()
    for k in range(scenario.n_ticks):
        t = k * dt
        typed = command_at(t)
        joystick_command(typed[:2], typed[2])
        try:
            state = estimate(measured)
            command = plan(t, state)
            output = track(t, state, command)
        except BidError as exc:
            why = exc.reason if isinstance(exc, NoPlanError) else str(exc)
            return RunEnd("fell", f"t = {t:.3f} s: {why}", exc, t, steps, max_leg)
        if command.stance_leg >= 0:
            steps += command.t_stance == 0.0
            feet = output.feet if output.feet is not None else state.true_feet
            length = leg_length(state, command, feet)
            if length > max_leg:  # max(max_leg, length), without the call
                max_leg = length
            if max_leg_length is not None and length > max_leg_length:
                return RunEnd("fell", f"t = {t:.3f} s: leg length {length:.3f} m exceeds "
                              f"max_leg_length = {max_leg_length:g} m", None, t, steps, max_leg)
        if non_finite(command, output):
            return RunEnd("fell", f"t = {t:.3f} s: non-finite force, torque or foot target",
                          None, t, steps, max_leg)
        f_ext = mean_force(t, dt)
        before_step(k, t, state, command, output, typed, f_ext)
        step(output.command, f_ext)
        integrate(dt)
        measured = measure()
        after_step(k, state, output, plant, measured)
        if on_tick is not None:
            on_tick(writer.row(k))
        q, v = measured.q, measured.v
        if not isfinite(q.dot(q) + v.dot(v)):  # ndarray.dot: np.dot without its dispatch
            fell = "non-finite state"
        else:
            fell = fell_why(measured)
        if fell is not None:
            return RunEnd("fell", f"t = {t + dt:.3f} s: {fell}", None, t + dt, steps, max_leg)
    return RunEnd("ok", "", None, None, steps, max_leg)


def prepare_run(controller: ControllerConfig | str, scenario: Scenario | str | None,
                options: RunOptions | None):
    """The run's controller (with ``options.gait`` applied), scenario and options, loaded by
    name where given one and checked (:func:`bid_wbc.validation.check_run`)."""
    if isinstance(controller, str):
        controller = load_controller(controller)
    if scenario is None:
        scenario = load_scenario("default")
    elif isinstance(scenario, str):
        scenario = load_scenario(scenario)
    options = options or RunOptions()
    if options.gait is not None and options.gait != controller.template.gait:
        controller = replace(controller, template=replace(controller.template, gait=options.gait))
    check_run(controller, scenario, options)
    return controller, scenario, options


def initial_state(controller: ControllerConfig, scenario: Scenario):
    """The initial CoM position (3,) [m] (the scenario's, else above the origin at the design
    apex) and the template's joystick starting under it, with the controller's shaping."""
    params = controller.template
    com_pos = np.array(scenario.com_pos if scenario.com_pos is not None
                       else (0.0, 0.0, params.z_apex_des), dtype=float)
    joystick = Joystick(pos=com_pos[:2], max_accel=params.command_accel,
                        max_yaw_accel=params.command_yaw_accel,
                        time_constant=params.command_time_constant)
    return com_pos, joystick


@np.errstate(over="ignore", invalid="ignore", divide="ignore")  # a diverging run "falls", quietly
def simulate(controller: ControllerConfig | str = "paper", scenario: Scenario | str | None = None,
             options: RunOptions | None = None,
             on_tick: Callable[[dict[str, np.ndarray]], None] | None = None, *,
             plant: Callable | None = None, estimator: Callable | None = None,
             template: Callable | None = None, tracker: Callable | None = None) -> RunResult:
    """Run the closed loop and return its log and summary.

    ``plant``, ``estimator``, ``template``, ``tracker``: a factory for a part of your own
    (``docs/extending.md``): it gets the run's default :class:`~bid_wbc.assembly.RunParts`
    and returns the part that replaces that one.

    The parts come from :func:`bid_wbc.assembly.build_run` (the plant, its estimator, the
    template and the tracker, with the run's fault models as wrappers); :func:`run_loop` runs
    them.  A robot that falls (no plan from its state, CoM at the floor, a non-finite value, the
    leg longer than its limit, the torso tilted over) ends the run with
    ``summary["status"] == "fell"``, a reason and ``summary["fall_time"]`` [s]; the log then
    holds the ticks before it.  ``on_tick(row)`` is called after each logged tick.

    Fault models (:func:`run_faults`: the scenario's ``faults``, overridden by
    ``options.faults``; see :mod:`bid_wbc.sim.faults`): the template and the tracker see the
    CoM state with its noise and bias (logged as ``com_pos_meas``, ``com_vel_meas``; the log's
    ``com_pos``, ``com_vel``, ``foot_pos`` stay true), the plant applies each command
    ``delay_ticks`` ticks late (``f_leg``, ``tau``: what it applied; ``f_contact``: what the
    tracker computed this tick) and has the mass error.

    Before anything runs, :func:`bid_wbc.validation.check_run` rejects (ConfigError) a run of
    more than ``options.max_ticks`` ticks, a stance shorter than two ticks, an initial CoM below
    the floor and a combination the loop cannot run (:func:`bid_wbc.assembly.check_combination`).
    The summary holds finite numbers only (JSON-safe); ``qp_fallbacks`` counts the ticks whose
    QP failed (iteration limit, infeasible) and used the fallback, ``qp_max_iterations`` the
    most iterations of one tick.
    """
    controller, scenario, options = prepare_run(controller, scenario, options)
    com_pos, joystick = initial_state(controller, scenario)
    faults = run_faults(scenario, options)
    factories = {name: factory for name, factory in (("plant", plant), ("estimator", estimator),
                                                     ("template", template), ("tracker", tracker))
                 if factory is not None}
    parts = build_run(controller, scenario, options, joystick, com_pos, faults, factories)
    writer = LogWriter(scenario.n_ticks, parts.template.joystick, parts.robot, faults.active,
                       parts.template, options.record_plan)
    end = run_loop(parts, scenario, writer, options.max_leg_length, on_tick)
    log = writer.finish()
    if parts.robot is not None:
        log["robot"] = np.array(str(options.robot))
    if scenario.terrain is not None and not scenario.terrain.is_flat:  # for the viewers
        log["terrain"] = np.array(json.dumps(scenario.terrain.to_table()))
    return RunResult(log, json_safe(_summary(log, end, controller, scenario, options, faults)),
                     end.error)


VERSIONED = ("bid-wbc", "numpy", "pin", "proxsuite", "mujoco", "drake")
"""The distributions whose versions a run's numbers depend on (summary.json's ``versions``)."""


@functools.cache
def software_versions() -> dict[str, str | None]:
    """The installed version of each of :data:`VERSIONED` (None: not installed): a log is the
    same to the bit for the same inputs and these versions (docs/contract.md)."""
    versions: dict[str, str | None] = {}
    for name in VERSIONED:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def _summary(log: dict, end: RunEnd, controller, scenario, options, faults) -> dict:
    ticks, dt = len(log["t"]), scenario.dt
    speed = np.linalg.norm(log["com_vel"][:, :2], axis=1)
    return {
        "status": end.status,
        "reason": end.reason,
        "fall_time": end.fall_time,
        "duration": ticks * dt,
        "ticks": ticks,
        "dt": dt,
        "mean_speed": float(speed.mean()) if ticks else 0.0,
        "steps": end.steps,
        "distance": float(np.linalg.norm(log["com_pos"][-1, :2] - log["com_pos"][0, :2])) if ticks else 0.0,
        "max_leg_force": float(np.linalg.norm(log["f_leg"], axis=1).max()) if ticks else 0.0,
        "max_leg_length": end.max_leg_length,
        "qp_fallbacks": int(np.count_nonzero(log["qp_status"] == 2)),
        "qp_max_iterations": int(log["qp_iterations"].max()) if ticks else 0,
        "controller": controller.name,
        "scenario": scenario.name,
        "options": asdict(options),
        "faults": asdict(faults),
        "versions": dict(software_versions()),
    }


def json_safe(value):
    """``value`` with every non-finite float (an overflowed mean of a diverging run) replaced by
    None, so that ``json.dumps(..., allow_nan=False)`` holds; numpy scalars become Python ones."""
    if isinstance(value, dict):
        return {key: json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(item) for item in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
