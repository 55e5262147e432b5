"""What a sweep checks before it writes anything: what the runner would reject for every run of
a setting, so that it is one ConfigError (``bid-wbc: error: ...``, exit 2) instead of a table of
error rows.

* every controller loads (a shipped name or a file that parses and validates);
* the base scenario loads;
* for each controller and control period, the reference run (no push, no fault) is one the
  loop accepts: :func:`bid_wbc.validation.check_run` (the stance at least two control periods,
  the initial CoM above the floor, a robot the loop simulates, the QP's ``[wbc]`` settings and
  the template mass equal to the robot's, the base scenario's faults and terrain), and the
  point mass runs the alternating gait;
* no run is longer than the tick cap (:data:`bid_wbc.validation.MAX_TICKS`): the reference run
  (``2 s + (settle_steps + 1) x 1 s``), ``run.duration``, or the shortest run of
  ``run.after_push`` (after the push's end) at each control period of the sweep.

What depends on a point's own values (a fault the controller cannot model, such as the Raibert
baseline with a floor change) stays an error row of that point.
"""
from __future__ import annotations

from ..errors import BidError, ConfigError
from ..validation import MAX_TICKS
from .runner import REFERENCE_TIME_PER_STEP, base_scenario
from .spec import RunTask, SweepSpec, is_multibody


def reference_duration(settle_steps: int) -> float:
    """The longest reference run [s] (it stops at its ``settle_steps + 1``-th touch-down)."""
    return 2.0 + (settle_steps + 1) * REFERENCE_TIME_PER_STEP


def check_sweep(spec: SweepSpec, tasks: list[RunTask]) -> None:
    """Raise a ConfigError naming the field for what would fail every run of a setting."""
    if not tasks:
        return
    check_tick_cap(spec, tasks)
    for controller in dict.fromkeys(t.controller for t in tasks):
        config = load_sweep_controller(controller, spec.source)
        for task in _one_per_period([t for t in tasks if t.controller == controller]):
            check_reference(config, task)


def load_sweep_controller(name: str, source: str | None):
    """The controller ``name`` loaded; a file that does not load is a ConfigError naming
    ``controller``."""
    from ..config import load_controller

    try:
        return load_controller(name)
    except BidError:
        raise
    except (OSError, ValueError, TypeError, KeyError) as exc:
        raise ConfigError("controller", name, f"cannot be loaded ({type(exc).__name__}: "
                          f"{exc})", source) from None


def _one_per_period(tasks: list[RunTask]) -> list[RunTask]:
    """One task per distinct control period of the sweep."""
    first: dict = {}
    for task in tasks:
        first.setdefault(task.params["dt"], task)
    return list(first.values())


def check_reference(config, task: RunTask) -> None:
    """The reference run of ``task`` (its controller, robot, tracker, base scenario and control
    period, no push, no fault) passes the loop's own checks."""
    from ..run import RunOptions
    from ..validation import check_run

    scenario = base_scenario(task, reference_duration(task.settings.settle_steps))
    options = RunOptions(tracker=task.tracker, robot=task.robot,
                         max_leg_length=task.settings.max_leg_length)
    check_run(config, scenario, options)
    gait = config.template.gait
    if gait != "alternating" and not is_multibody(task.robot):
        raise ConfigError("controller", task.controller, f"template.gait = {gait!r}: the point "
                          "mass runs the alternating gait only; a two_feet controller needs a "
                          "multibody robot", str(config.path) if config.path else None)


def _period(spec: SweepSpec, task: RunTask) -> tuple[float, str]:
    """The control period [s] of a task and the field it comes from."""
    dt = task.params["dt"]
    if dt is not None:
        field = "axes.dt" if "dt" in spec.axis_names else "fixed.dt" if "dt" in spec.fixed \
            else "dt"
        return dt, field
    return base_scenario(task, 1.0).dt, "scenario"


def check_tick_cap(spec: SweepSpec, tasks: list[RunTask]) -> None:
    """No run (reference run, ``run.duration``, the shortest ``run.after_push`` run) of the sweep
    is longer than :data:`MAX_TICKS` ticks at its control period."""
    settings = spec.settings
    seen = set()
    for task in tasks:
        p = task.params
        key = (p["dt"], p["push_force"] > 0, p["push_duration"])
        if key in seen:
            continue
        seen.add(key)
        dt, field = _period(spec, task)
        reference = reference_duration(settings.settle_steps)
        if reference / dt > MAX_TICKS:
            raise ConfigError(field, dt, f"the reference run (no push; up to {reference:g} s: "
                              f"2 s + (run.settle_steps + 1) x 1 s) would take "
                              f"{reference / dt:.3g} ticks; a run takes at most "
                              f"{MAX_TICKS:,} (dt >= {reference / MAX_TICKS:g} s)", spec.source)
        if settings.duration is not None:
            _check_length("run.duration", settings.duration, settings.duration, dt, spec.source)
        else:
            shortest = settings.after_push + (p["push_duration"] if p["push_force"] > 0 else 0.0)
            _check_length("run.after_push", settings.after_push, shortest, dt, spec.source)


def _check_length(field: str, value: float, seconds: float, dt: float, source) -> None:
    ticks = seconds / dt
    if ticks > MAX_TICKS:
        raise ConfigError(field, value, f"a run of {seconds:g} s or more at dt = {dt:g} s is "
                          f"{ticks:.3g} ticks; a run takes at most {MAX_TICKS:,} "
                          f"({MAX_TICKS * dt:g} s at this dt)", source)
