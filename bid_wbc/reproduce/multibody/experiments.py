"""The runs of the multibody comparison: the four runs of every scenario, their controllers and
run options (:data:`RUNS`, :func:`controllers`, :func:`run_one`), and the scenarios
(:data:`SCENARIOS`), whose titles and descriptions are written from their own parameters and
joystick keyframes.

* ``point_mass``: the paper's controller (``controllers/paper.toml``) on the paper's robot (a
  point mass with massless point feet), tracked by the whole-body QP;
* ``point_mass_biped_template``: the same point mass and QP (``paper.toml``'s ``[wbc]``) with
  the biped's template parameters (``controllers/biped3d.toml``'s ``[template]``: its sway
  offset and swing height), so that the template plans the same motion as for the biped;
* ``point_mass_direct``: that point mass with the template's leg force applied unprojected
  (tracker ``direct``): the template's own dead-beat property, free of the point foot's
  projection (29);
* ``biped3d``: the URDF biped in MuJoCo with ``controllers/biped3d.toml``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ...config import ControllerConfig, load_controller
from ...run import RunOptions, RunResult, simulate
from ...scenario import JoystickSchedule, Scenario
from ...sim import ForceWindow

__all__ = ["RUNS", "TRACKERS", "ScenarioSpec", "SCENARIOS", "controllers", "run_one",
           "robot_of", "run_duration"]

RUNS = (
    ("point_mass", "point mass (paper)"),
    ("point_mass_biped_template", "point mass, biped's template"),
    ("point_mass_direct", "point mass, biped's template, unprojected"),
    ("biped3d", "biped3d (MuJoCo)"),
)
"""(key, label) of the four runs of every scenario."""
TRACKERS = {"point_mass_direct": "direct"}
"""Runs that do not use the whole-body QP (default tracker: "qp")."""

FULL_DURATION = 12.0
"""Length of every run [s] (the documented run)."""
QUICK_DURATION = 3.0
"""Length of every run [s] in quick mode (tests)."""
RAMP_TIME = 2.0
"""The joystick goes from rest to the scenario's speed in this time [s] (linear)."""
YAW_RAMP_TIME = 1.0
"""The yaw rate is ramped in over this time [s]."""
PUSH_FORCE = 50.0
"""Lateral push [N], in +y."""
PUSH_LENGTH = 0.3
"""Length of the push [s]."""
PUSH_START = {False: 5.0, True: 2.0}
"""Start of the push [s], full run and quick run."""
PUSH_FOCUS_LEAD = 0.2
"""The force figures of the push scenario start this long [s] before the push."""
FOCUS = {False: 8.0, True: 2.0}
"""Where the force and contact figures look [s] (full, quick) when there is no push."""


def run_duration(quick: bool) -> float:
    """Length of every run [s]."""
    return QUICK_DURATION if quick else FULL_DURATION


def _accelerate(speed: float, duration: float, yaw_rate: float = 0.0,
                yaw_start: float = RAMP_TIME) -> JoystickSchedule:
    """0 -> ``speed`` [m/s] forward in :data:`RAMP_TIME`, then held; ``yaw_rate`` [rad/s]
    ramped in over :data:`YAW_RAMP_TIME` from ``yaw_start`` [s]."""
    if yaw_rate == 0.0:
        frames = [[0.0, 0.0, 0.0, 0.0], [RAMP_TIME, speed, 0.0, 0.0], [duration, speed, 0.0, 0.0]]
    else:
        frames = [[0.0, 0.0, 0.0, 0.0], [RAMP_TIME, speed, 0.0, 0.0],
                  [yaw_start, speed, 0.0, 0.0], [yaw_start + YAW_RAMP_TIME, speed, 0.0, yaw_rate],
                  [duration, speed, 0.0, yaw_rate]]
        frames = [f for i, f in enumerate(frames) if i == 0 or f[0] > frames[i - 1][0]]
    return JoystickSchedule(np.array(frames), "linear")


def _first_time(frames: np.ndarray, column: int, value: float) -> float:
    """Time [s] of the first keyframe whose ``column`` equals ``value``."""
    return float(frames[np.flatnonzero(frames[:, column] == value)[0], 0])


@dataclass(frozen=True)
class ScenarioSpec:
    """One scenario: forward ``speed`` [m/s], a ``yaw_rate`` [rad/s] ramped in from
    ``yaw_start`` (full, quick) [s], or a lateral push (``push``; the rest as ``same_as``)."""

    key: str
    letter: str                        # "(a)", ...
    name: str                          # the Scenario's name
    speed: float
    yaw_rate: float = 0.0
    yaw_start: tuple[float, float] = (RAMP_TIME, RAMP_TIME)
    push: bool = False
    same_as: str = ""                  # the letter of the scenario a push scenario repeats

    def build(self, quick: bool) -> Scenario:
        duration = run_duration(quick)
        joystick = _accelerate(self.speed, duration, self.yaw_rate, self.yaw_start[quick])
        pushes = ((ForceWindow((0.0, PUSH_FORCE, 0.0), PUSH_START[quick],
                               PUSH_START[quick] + PUSH_LENGTH),) if self.push else ())
        return Scenario(duration=duration, joystick=joystick, pushes=pushes, name=self.name)

    def focus(self, quick: bool) -> float:
        """Where the force and contact figures look [s]."""
        return PUSH_START[quick] - PUSH_FOCUS_LEAD if self.push else FOCUS[quick]

    @property
    def title(self) -> str:
        if self.push:
            return f"{self.letter} {self.speed:g} m/s, {PUSH_FORCE:g} N lateral push"
        if self.yaw_rate:
            return f"{self.letter} {self.speed:g} m/s turning at {self.yaw_rate:g} rad/s"
        return f"{self.letter} 0 -> {self.speed:g} m/s"

    def description(self, quick: bool) -> str:
        """What the scenario does, read from the scenario it builds."""
        scenario = self.build(quick)
        frames = scenario.joystick.keyframes
        ramp = _first_time(frames, 1, self.speed)
        if self.push:
            push = scenario.pushes[0]
            side = "left (+y)" if push.force[1] > 0 else "right (-y)"
            return (f"as {self.same_as}, with a {push.force[1]:g} N push to the {side} for "
                    f"{push.end - push.start:g} s from {push.start:g} s")
        if self.yaw_rate:
            full = _first_time(frames, 3, self.yaw_rate)
            start = float(frames[frames[:, 0] < full][-1, 0])
            radius = self.speed / self.yaw_rate
            return (f"joystick 0 -> {self.speed:g} m/s in {ramp:g} s, yaw rate 0 -> "
                    f"{self.yaw_rate:g} rad/s from {start:g} s to {full:g} s, then held to "
                    f"{scenario.duration:g} s (a full circle of {radius:g} m radius takes "
                    f"{2.0 * math.pi / self.yaw_rate:.1f} s)")
        return (f"joystick 0 -> {self.speed:g} m/s forward in {ramp:g} s (linear), then "
                f"{self.speed:g} m/s to the end ({scenario.duration:g} s)")


SCENARIOS = (
    ScenarioSpec("accelerate_1mps", "(a)", "multibody_accelerate_1mps", 1.0),
    ScenarioSpec("accelerate_2mps", "(b)", "multibody_accelerate_2mps", 2.0),
    ScenarioSpec("push_50N", "(c)", "multibody_push_50N", 1.0, push=True, same_as="(a)"),
    ScenarioSpec("turn_1.5mps_0.5rad", "(d)", "multibody_turn", 1.5, yaw_rate=0.5,
                 yaw_start=(2.0, 1.5)),
)
"""The scenarios, each run by every run of :data:`RUNS`."""


def controllers() -> dict[str, ControllerConfig]:
    """The runs' controllers: paper, paper's [wbc] with the biped's template, biped3d."""
    paper = load_controller("paper")
    biped = load_controller("biped3d")
    mixed = ControllerConfig(name="paper_wbc_biped3d_template",
                             template=replace(biped.template, gait="alternating"),
                             wbc=paper.wbc, path=None)
    return {"point_mass": paper, "point_mass_biped_template": mixed,
            "point_mass_direct": mixed, "biped3d": biped}


def robot_of(key: str) -> str:
    """The robot of run ``key``."""
    return "biped3d" if key == "biped3d" else "point_mass_biped"


def run_one(key: str, controller: ControllerConfig, scenario: Scenario) -> RunResult:
    """Simulate run ``key`` (of :data:`RUNS`) of ``scenario``."""
    return simulate(controller, scenario,
                    RunOptions(tracker=TRACKERS.get(key, "qp"), robot=robot_of(key)))
