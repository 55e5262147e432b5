"""The closed loop: joystick -> template -> tracker (QP / projection) -> simulator -> log.

>>> from bid_wbc.run import simulate, RunOptions
>>> result = simulate("paper", scenario, RunOptions(tracker="projection"))
>>> result.summary["status"], result.log["com_pos"].shape
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .config import ControllerConfig, load_controller
from .errors import BidError, ConfigError, NoPlanError
from .log import LogBuffer, save_log
from .scenario import Scenario, load_scenario
from .sim import ForceSchedule, PointMassBiped
from .template import BidPlanner, Joystick, planned_path
from .tracking import DirectTracker, ProjectionTracker, WbcTracker

TRACKERS = ("qp", "projection", "direct")
PLAN_POINTS_PER_SEGMENT = 8


@dataclass(frozen=True)
class RunOptions:
    """How the loop runs.

    ``tracker``: "qp" (whole-body QP, default), "projection" (29) or "direct" (no projection);
    ``robot``: robot description for the QP; ``max_leg_length`` [m]: optional leg-length limit
    of the simulator (None: unlimited, as in the paper); ``record_plan``: log the planned CoM
    path (``com_plan``) for viewers; ``strict_qp``: raise instead of using the QP fallback.
    """

    tracker: str = "qp"
    robot: str = "point_mass_biped"
    max_leg_length: float | None = None
    record_plan: bool = False
    strict_qp: bool = False

    def __post_init__(self) -> None:
        if self.tracker not in TRACKERS:
            raise ConfigError("tracker", self.tracker, f"one of {', '.join(TRACKERS)}")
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
        (out / "summary.json").write_text(json.dumps(self.summary, indent=2) + "\n")
        return out


def make_tracker(controller: ControllerConfig, options: RunOptions):
    """The tracker named by ``options.tracker`` for this controller."""
    params = controller.template
    if options.tracker == "direct":
        return DirectTracker()
    if options.tracker == "projection":
        return ProjectionTracker()
    from .robot import load_robot
    from .wbc import WbcSettings

    robot = load_robot(options.robot)
    if abs(robot.mass - params.mass) > 1e-6 * params.mass:
        raise ConfigError("template.mass", params.mass,
                          f"must equal the mass of robot {robot.name!r} ({robot.mass:g} kg): the "
                          "template plans the CoM force for this mass", str(controller.path))
    settings = WbcSettings.from_table(controller.wbc, str(controller.path) if controller.path else None)
    if options.strict_qp:
        settings = settings.with_strict(True)
    return WbcTracker(robot, settings, params.mass, params.gravity)


def simulate(controller: ControllerConfig | str = "paper", scenario: Scenario | str | None = None,
             options: RunOptions | None = None,
             on_tick: Callable[[dict[str, np.ndarray]], None] | None = None) -> RunResult:
    """Run the closed loop and return its log and summary.

    A robot that falls (no plan from its state, CoM at the floor, a non-finite value, the leg
    longer than its limit) ends the run with ``summary["status"] == "fell"`` and a reason; the
    log then holds the ticks before it.  ``on_tick(row)`` is called after each logged tick.
    """
    if isinstance(controller, str):
        controller = load_controller(controller)
    if scenario is None:
        scenario = load_scenario("default")
    elif isinstance(scenario, str):
        scenario = load_scenario(scenario)
    options = options or RunOptions()
    params = controller.template
    dt = scenario.dt
    n_ticks = int(round(scenario.duration / dt))

    com_pos = np.array(scenario.com_pos if scenario.com_pos is not None
                       else (0.0, 0.0, params.z_apex_des), dtype=float)
    joystick = Joystick(pos=com_pos[:2])
    planner = BidPlanner(params, dt, joystick)
    robot = PointMassBiped(params.mass, params.gravity, com_pos, scenario.com_vel,
                           planner.lift_pos, options.max_leg_length)
    tracker = make_tracker(controller, options)
    pushes = ForceSchedule(scenario.pushes)
    schedule = scenario.joystick
    plan_points = 5 * PLAN_POINTS_PER_SEGMENT if options.record_plan else 0
    buf = LogBuffer(n_ticks, plan_points)
    a = buf.arrays
    status, reason, error = "ok", "", None
    stance_steps = 0
    max_leg = 0.0

    for k in range(n_ticks):
        t = k * dt
        vx, vy, yaw_rate = schedule.at(t)
        joystick.command((vx, vy), yaw_rate)
        try:
            out = planner.step(t, robot.com_pos, robot.com_vel)
        except NoPlanError as exc:
            status, reason, error = "fell", f"t = {t:.3f} s: {exc.reason}", exc
            break
        robot.place_feet(out.foot_refs, out.stance_leg)
        stance_foot = robot.feet[out.stance_leg] if out.stance_leg >= 0 else None
        if stance_foot is not None:
            if out.t_stance == 0.0:
                stance_steps += 1
            length = robot.leg_length()
            max_leg = max(max_leg, length)
            if robot.leg_length_exceeded():
                status, reason = "fell", (f"t = {t:.3f} s: leg length {length:.3f} m exceeds "
                                          f"max_leg_length = {options.max_leg_length:g} m")
                break
        try:
            tracked = tracker.track(robot.com_pos, robot.com_vel, stance_foot, out.f_leg_des)
        except BidError as exc:
            status, reason, error = "fell", f"t = {t:.3f} s: {exc}", exc
            break
        f_ext = pushes.mean_force(t, dt)
        f_leg = tracked.f_leg
        if not math.isfinite(f_leg[0] + f_leg[1] + f_leg[2] + out.foot_targets.sum()):
            status, reason = "fell", f"t = {t:.3f} s: non-finite leg force or foot target"
            break

        a["t"][k] = t
        a["com_pos"][k] = robot.com_pos
        a["com_vel"][k] = robot.com_vel
        a["phase"][k] = out.phase
        a["stance_leg"][k] = out.stance_leg
        a["foot_pos"][k] = robot.feet
        a["f_leg"][k] = f_leg
        a["f_leg_des"][k] = out.f_leg_des if out.stance_leg >= 0 else 0.0
        a["f_ext"][k] = f_ext
        a["foot_targets"][k] = out.foot_targets
        a["target_legs"][k] = out.target_legs
        a["joystick_pos"][k] = joystick.pos
        a["joystick_yaw"][k] = joystick.yaw
        a["cmd_vel"][k] = (vx, vy)
        a["cmd_yaw_rate"][k] = yaw_rate
        a["t_stance"][k] = out.t_stance
        a["qp_status"][k] = tracked.qp_status
        a["qp_iterations"][k] = tracked.qp_iterations
        a["qp_active"][k] = tracked.qp_active
        a["f_contact"][k] = f_leg
        if plan_points:
            a["com_plan"][k] = planned_path(out, t, robot.com_pos, robot.com_vel, params.gravity,
                                            PLAN_POINTS_PER_SEGMENT)
        buf.size = k + 1
        if on_tick is not None:
            on_tick(buf.row(k))

        robot.step(f_leg, f_ext, dt)
        joystick.integrate(dt)
        state = robot.com_pos
        if not math.isfinite(state[0] + state[1] + state[2] + robot.com_vel.sum()):
            status, reason = "fell", f"t = {t + dt:.3f} s: non-finite CoM state"
            break

    log = buf.finish()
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
        "controller": controller.name,
        "scenario": scenario.name,
        "options": asdict(options),
    }
    return RunResult(log, summary, error)
