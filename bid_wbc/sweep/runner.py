"""One run of a sweep, as a worker executes it: task -> row (a dict of plain values).

**Push onset.**  A push starts at ``t_TD(k) + push_phase * stride``: ``t_TD(k)`` is the
``k``-th touch-down (``k = run.settle_steps``, 1 the first) of the *reference run*, the same
controller, robot, tracker, joystick and control period without push or faults, and
``stride = t_TD(k+1) - t_TD(k)`` its next step (touch-down to touch-down, one leg to the other;
0.44 s for the paper at 1 m/s).  ``push_phase = 0`` pushes at that touch-down, 0.34 at the
paper's lift-off (stance 0.15 s), 1 at the next touch-down.  The reference run is
deterministic and computed once per worker and setting.

**Perturbation time and run length.**  ``t_perturb`` is the push onset (no push: ``t_TD(k)``);
the metrics (:mod:`bid_wbc.sweep.metrics`) count from it.  A run lasts ``run.duration`` when set,
else until ``run.after_push`` seconds after the push ends (``t_perturb + push_duration +
after_push``; with no push ``t_TD(k) + after_push``).

**Outcome.**  ``status`` is "ok" or "fell" (the loop's, with its reason and ``fall_time``, the
end of the last tick), or "error" when the run could not be run or finished: a ConfigError (a
run the loop refuses at this point, such as the Raibert baseline with a floor change; what
would fail every run, such as an unknown controller, is refused before the sweep starts,
:mod:`bid_wbc.sweep.checks`), any exception, the time budget exceeded, or (set by the engine)
a worker that died.  The budget counts from the start
of :func:`execute`: the run and, for the first run of a setting in a worker, its reference
run.
"""
from __future__ import annotations

import functools
import math
import time
import traceback

from ..run import RunOptions, simulate
from ..scenario import JoystickSchedule, Scenario, load_scenario
from ..sim import ForceWindow
from ..sim.faults import Faults
from .axes import FAULT_AXES
from .metrics import run_metrics
from .spec import RunTask

REFERENCE_TIME_PER_STEP = 1.0
"""Reference runs last ``2 s + (settle_steps + 1) * this`` [s] at most (the paper's step is
0.44 s)."""
BUDGET_CHECK_TICKS = 100
"""The time budget is checked every this many ticks."""


class BudgetExceeded(Exception):
    """A run took longer (wall clock) than its time budget."""


class _Enough(Exception):
    """Stops a reference run once it has the touch-downs it needs."""


def base_scenario(task: RunTask, duration: float, pushes: tuple = ()) -> Scenario:
    """The scenario of a run: the base scenario (or a constant joystick) with the run's speed,
    yaw rate, control period, length and extra pushes."""
    p = task.params
    if task.scenario is None:
        scenario = Scenario(duration=duration, dt=p["dt"],
                            joystick=JoystickSchedule.constant(p["speed"], 0.0, p["yaw_rate"]),
                            name="sweep")
        return scenario.with_overrides(pushes=tuple(pushes))
    base = _load_scenario(task.scenario)
    speed = None if p["speed"] is None else (p["speed"], 0.0)
    joystick = base.joystick.overridden(speed, p["yaw_rate"])
    return base.with_overrides(duration=duration, dt=p["dt"] if p["dt"] is not None else base.dt,
                               joystick=joystick, pushes=tuple(base.pushes) + tuple(pushes))


@functools.lru_cache(maxsize=8)
def _load_scenario(name: str) -> Scenario:
    return load_scenario(name)


def reference_key(task: RunTask) -> tuple:
    p = task.params
    return (task.controller, task.robot, task.tracker, task.scenario, p["speed"], p["yaw_rate"],
            p["dt"], task.settings.max_leg_length, task.settings.settle_steps)


_REFERENCES: dict[tuple, tuple[float, float]] = {}


def _reference(task: RunTask) -> tuple[float, float]:
    settle = task.settings.settle_steps
    scenario = base_scenario(task, 2.0 + (settle + 1) * REFERENCE_TIME_PER_STEP)
    touchdowns: list[float] = []

    def on_tick(row) -> None:
        if row["stance_leg"] >= 0 and row["t_stance"] == 0.0:
            touchdowns.append(float(row["t"]))
            if len(touchdowns) > settle:
                raise _Enough

    options = RunOptions(tracker=task.tracker, robot=task.robot,
                         max_leg_length=task.settings.max_leg_length)
    try:
        result = simulate(task.controller, scenario, options, on_tick=on_tick)
    except _Enough:
        return touchdowns[settle - 1], touchdowns[settle] - touchdowns[settle - 1]
    summary = result.summary
    raise RuntimeError(f"reference run (no push, no faults) {summary['status']} with "
                       f"{len(touchdowns)} touch-downs, {settle + 1} needed"
                       + (f": {summary['reason']}" if summary["reason"] else ""))


def reference_touchdown(task: RunTask) -> tuple[float, float]:
    """``t_TD(k)`` [s] and the stride after it [s] of the task's reference run (cached per
    worker process; a failed reference raises each time)."""
    key = reference_key(task)
    if key not in _REFERENCES:
        if len(_REFERENCES) > 1024:
            _REFERENCES.clear()
        _REFERENCES[key] = _reference(task)
    return _REFERENCES[key]


def push_vector(params: dict) -> tuple[float, float, float]:
    """The push force (3,) [N] from magnitude, horizontal angle and elevation [deg]."""
    f = params["push_force"]
    az, el = math.radians(params["push_angle"]), math.radians(params["push_elevation"])
    return (f * math.cos(el) * math.cos(az), f * math.cos(el) * math.sin(az), f * math.sin(el))


def execute(task: RunTask) -> dict:
    """Run ``task``; never raises: a failure is a row with status "error" and its reason."""
    started = time.perf_counter()
    try:
        row = _execute(task, started)
    except BudgetExceeded as exc:
        row = {"status": "error", "reason": str(exc)}
    except Exception as exc:  # noqa: BLE001 - every failure of one run is a row
        where = traceback.extract_tb(exc.__traceback__)[-1]
        row = {"status": "error",
               "reason": f"{type(exc).__name__}: {exc} ({where.filename.rsplit('/', 1)[-1]}:"
                         f"{where.lineno})"}
    row["wall_time"] = time.perf_counter() - started
    return row


def _execute(task: RunTask, started: float) -> dict:
    p = task.params
    settings = task.settings
    faults = Faults(**{name: p[name] for name in FAULT_AXES}, seed=task.seed)
    options = RunOptions(tracker=task.tracker, robot=task.robot,
                         max_leg_length=settings.max_leg_length, faults=faults)
    t_td, stride = reference_touchdown(task)
    pushes: tuple = ()
    row: dict = {}
    if p["push_force"] > 0:
        t_perturb = t_td + p["push_phase"] * stride
        end = t_perturb + p["push_duration"]
        pushes = (ForceWindow(push_vector(p), t_perturb, end),)
        row.update(push_start=t_perturb, push_end=end)
    else:
        t_perturb, end = t_td, t_td
    duration = settings.duration if settings.duration is not None else end + settings.after_push
    if t_perturb >= duration:
        raise ValueError(f"the perturbation at {t_perturb:.3f} s is after the run's end "
                         f"(run.duration = {duration:g} s)")
    scenario = base_scenario(task, duration, pushes)
    budget = settings.time_budget
    ticks = [0]

    def on_tick(_row) -> None:
        ticks[0] += 1
        if ticks[0] % BUDGET_CHECK_TICKS == 0 and time.perf_counter() - started > budget:
            raise BudgetExceeded(f"time budget of {budget:g} s exceeded after "
                                 f"{ticks[0]} ticks ({ticks[0] * scenario.dt:.2f} s simulated)")

    result = simulate(task.controller, scenario, options, on_tick=on_tick)
    summary = result.summary
    fell = summary["status"] == "fell"
    row.update(status=summary["status"], reason=summary["reason"], t_perturb=t_perturb,
               duration=duration, fall_time=summary["duration"] if fell else None,
               sim_time=summary["duration"])
    row.update(run_metrics(result.log, t_perturb, fell))
    return row
