"""The closed loop: joystick -> template -> tracker (QP / projection) -> simulator -> log.

>>> from bid_wbc.run import simulate, RunOptions
>>> result = simulate("paper", scenario, RunOptions(tracker="projection"))
>>> result.summary["status"], result.log["com_pos"].shape
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from .config import GAITS, ControllerConfig, load_controller
from .errors import BidError, ConfigError, NoPlanError
from .log import FAULT_FIELDS, LogBuffer, save_log
from .scenario import Scenario, load_scenario
from .pipeline import MultibodyPipeline, PointMassPipeline
from .sim import ForceSchedule
from .sim.faults import DelayLine, Faults, MeasurementError, merge
from .sim.ground import PlantGround
from .terrain import flat as flat_terrain
from .template import BidPlanner, Joystick
from .validation import MAX_TICKS, check_max_ticks, check_run

TRACKERS = ("qp", "projection", "direct")
PLAN_POINTS_PER_SEGMENT = 8


@dataclass(frozen=True)
class RunOptions:
    """How the loop runs.

    ``tracker``: "qp" (whole-body QP, default), "projection" (29) or "direct" (no projection);
    ``robot``: robot description (a robot with ``rigid_foot`` feet runs in MuJoCo);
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

    def __post_init__(self) -> None:
        check_max_ticks(self.max_ticks)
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

    def save(self, out_dir: str | Path) -> Path:
        """Write ``out_dir/log.npz`` and ``out_dir/summary.json``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        save_log(self.log, out / "log.npz")
        (out / "summary.json").write_text(json.dumps(self.summary, indent=2, allow_nan=False)
                                          + "\n")
        return out


def run_faults(scenario: Scenario, options: RunOptions) -> Faults:
    """The faults of a run: the scenario's, each field that ``options.faults`` sets (not the
    default) replaced by the options' value."""
    return merge(scenario.faults, options.faults)


def make_pipeline(controller: ControllerConfig, scenario: Scenario, options: RunOptions,
                  joystick: Joystick, com_pos: np.ndarray, faults: Faults | None = None):
    """The template, and the plant with its tracker, for this run: the point mass for robots
    with massless legs (or without the QP), MuJoCo for URDF robots with feet.  The template is
    the controller's kind: :class:`~bid_wbc.template.BidPlanner`, or for a controller with a
    ``[raibert]`` table :class:`~bid_wbc.baseline.RaibertPlanner` (point mass only).
    ``faults``: the plant's mass is the template's times (1 + mass_error / 100)."""
    params = controller.template
    mass_scale = 1.0 if faults is None else 1.0 + faults.mass_error / 100.0
    robot = None
    if options.tracker == "qp" or options.robot != RunOptions.robot:
        from .robot import load_robot

        robot = load_robot(options.robot)
    if robot is not None and robot.contact_model == "rigid_foot":
        if options.tracker != "qp":
            raise ConfigError("tracker", options.tracker,
                              f"robot {robot.name!r} (a multibody robot with feet) runs with the "
                              "whole-body QP only (drop --no-qp / --no-projection)")
        if controller.kind != "bid":
            raise ConfigError("controller", controller.name, "the Raibert baseline runs on the "
                              "point mass (massless legs) only", str(controller.path))
        if options.max_leg_length is not None:
            raise ConfigError("max_leg_length", options.max_leg_length,
                              "a point-mass option; a multibody robot's legs have their length")
        terrain = scenario.terrain if scenario.terrain is not None \
            and not scenario.terrain.is_flat else None
        pipeline = MultibodyPipeline(controller, robot, com_pos, scenario.com_vel, scenario.dt,
                                     options.strict_qp, mass_scale, terrain)
        planner = BidPlanner(params, scenario.dt, joystick, foot_start=pipeline.initial_feet,
                             terrain=terrain)
        return planner, pipeline
    if robot is not None and robot.contact_model != "massless_leg_point_foot":
        raise ConfigError("robot", options.robot,
                          f"contact model {robot.contact_model!r} cannot be simulated: the loop "
                          "simulates massless legs (the point mass) and rigid_foot robots")
    if params.gait != "alternating":
        raise ConfigError("template.gait", params.gait,
                          "the point mass has one leg force: only \"alternating\"",
                          str(controller.path) if controller.path else None)
    terrain, ground = run_terrain(controller, scenario, faults or Faults())
    if controller.kind == "raibert":  # on the flat floor only (validation.check_faults)
        from .baseline import RaibertPlanner

        planner = RaibertPlanner(params, controller.raibert, scenario.dt, joystick)
    else:
        planner = BidPlanner(params, scenario.dt, joystick, terrain=terrain)
    pipeline = PointMassPipeline(controller, options.tracker, robot, com_pos, scenario.com_vel,
                                 planner.lift_pos, scenario.dt, options.strict_qp, mass_scale,
                                 ground)
    return planner, pipeline


def run_terrain(controller: ControllerConfig, scenario: Scenario, faults: Faults):
    """The template's terrain and the plant's ground of a point-mass run: (None, None) on the
    flat floor without a floor fault (the paper's loop, unchanged); else the scenario's terrain
    (the template's flat floor when it has none) and a :class:`PlantGround` with the floor
    fault of the run's ``faults`` (``floor_height``, ``floor_step``)."""
    terrain = scenario.terrain
    floor_fault = faults.floor_step >= 1 and faults.floor_height != 0.0
    if (terrain is None or terrain.is_flat) and not floor_fault:
        return None, None
    if terrain is None or terrain.is_flat:
        terrain = flat_terrain(controller.template.z_floor)
    return terrain, PlantGround(terrain, faults.floor_height, faults.floor_step)


@np.errstate(over="ignore", invalid="ignore", divide="ignore")  # a diverging run "falls", quietly
def simulate(controller: ControllerConfig | str = "paper", scenario: Scenario | str | None = None,
             options: RunOptions | None = None,
             on_tick: Callable[[dict[str, np.ndarray]], None] | None = None) -> RunResult:
    """Run the closed loop and return its log and summary.

    The one loop for every plant: each tick it measures the plant, computes the CoM state
    (directly for the point mass, with Pinocchio for a multibody robot), lets the template plan,
    the tracker command, and the plant step.  A robot that falls (no plan from its state, CoM
    at the floor, a non-finite value, the leg longer than its limit, the torso tilted over)
    ends the run with ``summary["status"] == "fell"`` and a reason; the log then holds the
    ticks before it.  ``on_tick(row)`` is called after each logged tick.

    Fault models (:func:`run_faults`: the scenario's ``faults``, overridden by
    ``options.faults``; see :mod:`bid_wbc.sim.faults`): the template and the tracker see the
    CoM state with its noise and bias (logged as ``com_pos_meas``, ``com_vel_meas``; the log's
    ``com_pos``, ``com_vel``, ``foot_pos`` stay true), the plant applies each command
    ``delay_ticks`` ticks late (``f_leg``, ``tau``: what it applied; ``f_contact``: what the
    tracker computed this tick) and has the mass error.  Without faults none of this runs.

    Before anything runs, :func:`bid_wbc.validation.check_run` rejects (ConfigError) a run of
    more than ``options.max_ticks`` ticks, a stance shorter than two ticks, an initial CoM below
    the floor and a robot the loop cannot simulate.  The summary holds finite numbers only
    (JSON-safe); ``qp_fallbacks`` counts the ticks whose QP failed (iteration or time limit,
    infeasible) and used the fallback, ``qp_max_iterations`` the most iterations of one tick.
    """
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
    params = controller.template
    dt = scenario.dt
    n_ticks = scenario.n_ticks

    com_pos = np.array(scenario.com_pos if scenario.com_pos is not None
                       else (0.0, 0.0, params.z_apex_des), dtype=float)
    joystick = Joystick(pos=com_pos[:2], max_accel=params.command_accel,
                        max_yaw_accel=params.command_yaw_accel,
                        time_constant=params.command_time_constant)
    faults = run_faults(scenario, options)
    planner, pipeline = make_pipeline(controller, scenario, options, joystick, com_pos, faults)
    plant = pipeline.plant
    faulty = faults.active
    sensor = MeasurementError(faults) if faulty else None
    delay = DelayLine(faults.delay_ticks, horizon=n_ticks) if faulty else None
    sensed = pipeline.sensed_contact
    pushes = ForceSchedule(scenario.pushes)
    schedule = scenario.joystick
    plan_points = 5 * PLAN_POINTS_PER_SEGMENT if options.record_plan else 0
    buf = LogBuffer(n_ticks, plan_points,
                    dict(pipeline.log_fields(), **(FAULT_FIELDS if faulty else {})))
    a = buf.arrays
    status, reason, error = "ok", "", None
    stance_steps = 0
    max_leg = 0.0
    meas = plant.measure()

    for k in range(n_ticks):
        t = k * dt
        vx, vy, yaw_rate = schedule.at(t)
        joystick.command((vx, vy), yaw_rate)
        try:
            if faulty:
                true_pos, true_vel = pipeline.true_com_state(meas)
                pos_offset, vel_offset = sensor.offsets()
                seen = pipeline.shifted(meas, pos_offset, vel_offset)
            else:
                seen = meas
            com, com_vel = pipeline.com_state(seen)
            out = planner.step(t, com, com_vel, seen.foot_contact if sensed else None,
                               pipeline.feet())
            tick, feet = pipeline.track(t, seen, out, com, com_vel, joystick, joystick.yaw_rate)
            if faulty:
                feet = pipeline.true_feet(feet, pos_offset)
            else:
                true_pos, true_vel = com, com_vel
        except NoPlanError as exc:
            status, reason, error = "fell", f"t = {t:.3f} s: {exc.reason}", exc
            break
        except BidError as exc:
            status, reason, error = "fell", f"t = {t:.3f} s: {exc}", exc
            break
        if out.stance_leg >= 0:
            if out.t_stance == 0.0:
                stance_steps += 1
            foot = feet[out.stance_leg] if len(out.stance_legs) == 1 else feet.mean(axis=0)
            d = true_pos - foot
            length = math.sqrt(d @ d)
            max_leg = max(max_leg, length)
            if options.max_leg_length is not None and length > options.max_leg_length:
                status, reason = "fell", (f"t = {t:.3f} s: leg length {length:.3f} m exceeds "
                                          f"max_leg_length = {options.max_leg_length:g} m")
                break
        f_ext = pushes.mean_force(t, dt)
        f_contact = tick.f_contact
        if not math.isfinite(f_contact[0] + f_contact[1] + f_contact[2] + out.foot_targets.sum()
                             + tick.tau.sum()):
            status, reason = "fell", f"t = {t:.3f} s: non-finite force, torque or foot target"
            break

        a["t"][k] = t
        a["com_pos"][k] = true_pos
        a["com_vel"][k] = true_vel
        if faulty:
            a["com_pos_meas"][k] = com
            a["com_vel_meas"][k] = com_vel
        a["phase"][k] = out.phase
        a["stance_leg"][k] = out.stance_leg
        a["foot_pos"][k] = feet
        a["f_leg_des"][k] = out.f_leg_des if out.stance_leg >= 0 else 0.0
        a["f_ext"][k] = f_ext
        a["foot_targets"][k] = out.foot_targets
        a["target_legs"][k] = out.target_legs
        a["joystick_pos"][k] = joystick.pos
        a["joystick_yaw"][k] = joystick.yaw
        a["cmd_vel"][k] = (vx, vy)
        a["cmd_yaw_rate"][k] = yaw_rate
        a["t_stance"][k] = out.t_stance
        a["qp_status"][k] = tick.qp_status
        a["qp_iterations"][k] = tick.qp_iterations
        a["qp_active"][k] = tick.qp_active
        a["f_contact"][k] = f_contact
        a["com_td_target"][k] = out.com_td_target
        if plan_points:
            a["com_plan"][k] = planner.planned_path(out, t, com, com_vel,
                                                    PLAN_POINTS_PER_SEGMENT)

        applied = delay.push(tick) if faulty else tick
        plant.step(applied.command, f_ext)
        joystick.integrate(dt)
        meas_after = plant.measure()
        a["f_leg"][k] = pipeline.applied_force(meas_after, applied)
        pipeline.write_log(a, k, meas, tick, meas_after, applied)
        buf.size = k + 1
        if on_tick is not None:
            on_tick(buf.row(k))

        meas = meas_after
        if not math.isfinite(meas.q @ meas.q + meas.v @ meas.v):
            status, reason = "fell", f"t = {t + dt:.3f} s: non-finite state"
            break
        fall = pipeline.fall_reason(meas)
        if fall is not None:
            status, reason = "fell", f"t = {t + dt:.3f} s: {fall}"
            break

    log = buf.finish()
    if isinstance(pipeline, MultibodyPipeline):
        log["robot"] = np.array(str(options.robot))
    if scenario.terrain is not None and not scenario.terrain.is_flat:  # for the viewers
        log["terrain"] = np.array(json.dumps(scenario.terrain.to_table()))
    ticks = buf.size
    speed = np.linalg.norm(log["com_vel"][:, :2], axis=1)
    summary = {
        "status": status,
        "reason": reason,
        "duration": ticks * dt,
        "ticks": ticks,
        "dt": dt,
        "mean_speed": float(speed.mean()) if ticks else 0.0,
        "steps": stance_steps,
        "distance": float(np.linalg.norm(log["com_pos"][-1, :2] - log["com_pos"][0, :2])) if ticks else 0.0,
        "max_leg_force": float(np.linalg.norm(log["f_leg"], axis=1).max()) if ticks else 0.0,
        "max_leg_length": max_leg,
        "qp_fallbacks": int(np.count_nonzero(log["qp_status"] == 2)),
        "qp_max_iterations": int(log["qp_iterations"].max()) if ticks else 0,
        "controller": controller.name,
        "scenario": scenario.name,
        "options": asdict(options),
        "faults": asdict(faults),
    }
    return RunResult(log, json_safe(summary), error)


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
