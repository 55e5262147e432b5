"""``bid-wbc run``: the scenario from the options, the run, its outputs written whole."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from .common import (EXIT_FELL, EXIT_OK, _fell_note, _fmt, _plural, _robot_mass,
                     _summary_json)
from .parser import UsageError, _floats, parse_push, FAULT_OPTIONS

def _faults_from_args(args, scenario):
    """The scenario with the fault options applied, and those options as given (for the
    summary's ``overrides``); a bad value is a UsageError naming the option."""
    from dataclasses import replace

    from ..errors import ConfigError

    given = {name: getattr(args, name) for name in FAULT_OPTIONS
             if getattr(args, name) is not None}
    if not given:
        return scenario, {}
    changes = dict(given)
    for name in ("com_pos_bias", "com_vel_bias"):
        if name in changes:
            changes[name] = tuple(_floats(changes[name], 3, FAULT_OPTIONS[name]))
    try:
        faults = replace(scenario.faults, **changes)
    except ConfigError as exc:
        name = exc.field.removeprefix("faults.")
        option = FAULT_OPTIONS.get(name)
        if option is None:
            raise
        raise UsageError(f"{option} = {str(given[name])!r}: {exc.allowed}") from None
    return scenario.with_overrides(faults=faults), given


def _scenario_from_args(args):
    """The scenario with the command line's overrides, and those overrides (for the summary).

    ``--speed`` / ``--yaw-rate`` replace only their columns of a ``--scenario``'s joystick
    schedule; without ``--scenario`` they select the "constant" scenario (that command for the
    default duration, no push).  ``--push`` windows are added to the scenario's.
    """
    from ..scenario import MAX_SPEED, JoystickSchedule, check_push_windows, load_scenario

    scenario = load_scenario(args.scenario or "default")
    overrides: dict = {}
    changes: dict = {}
    speed = None
    if args.speed is not None:
        speed = _floats(args.speed, 2, "--speed")
        if any(abs(v) > MAX_SPEED for v in speed):
            raise UsageError(f"--speed = {args.speed!r}: |vx|, |vy| must be <= {MAX_SPEED:g} m/s")
        overrides["speed"] = speed
    if args.yaw_rate is not None:
        overrides["yaw_rate"] = args.yaw_rate
    if speed is not None or args.yaw_rate is not None:
        if args.scenario is None:
            vx, vy = speed or (0.0, 0.0)
            changes.update(joystick=JoystickSchedule.constant(vx, vy, args.yaw_rate or 0.0),
                           pushes=(), name="constant")
        else:
            changes["joystick"] = scenario.joystick.overridden(speed, args.yaw_rate)
    for key in ("duration", "dt"):
        if getattr(args, key) is not None:
            changes[key] = overrides[key] = getattr(args, key)
    pushes = [parse_push(p) for p in args.push]
    if pushes:
        changes["pushes"] = tuple(changes.get("pushes", scenario.pushes)) + tuple(pushes)
        overrides["push"] = list(args.push)
    if changes:
        scenario = scenario.with_overrides(**changes)
    check_push_windows(pushes, scenario.duration, "--push")
    scenario, fault_overrides = _faults_from_args(args, scenario)
    if fault_overrides:
        overrides["faults"] = fault_overrides
    return scenario, overrides


class _LazyLiveView:
    """``--view``: starts Meshcat and the live view at the first tick, so that a run whose
    setup fails (bad robot, mass mismatch, ...) starts no server and prints only its error.
    ``seconds`` is the wall-clock time spent in the viewer (waiting for a browser, real-time
    pacing, drawing), which the printed compute rate leaves out."""

    def __init__(self, mass: float, dt: float, robot: str | None, terrain=None):
        """``mass`` [kg] scales the force arrows (1 m per weight); ``robot``: the multibody
        robot drawn, None for the point mass."""
        self.mass, self.dt, self.robot, self.terrain = mass, dt, robot, terrain
        self._view = None
        self.seconds = 0.0

    def on_tick(self, row: dict) -> None:
        started = time.perf_counter()
        try:
            self._draw(row)
        finally:
            self.seconds += time.perf_counter() - started

    def _draw(self, row: dict) -> None:
        if self._view is None:
            from ..viz import LiveView, start_server

            vis, url = start_server()
            print(f"Meshcat viewer: {url}", flush=True)
            print("waiting for a browser to open the viewer...", flush=True)
            self._view = LiveView(vis, mass=self.mass, dt=self.dt, wait=True, robot=self.robot,
                                  terrain=self.terrain)
        self._view.on_tick(row)


def _default_controller(args):
    """``--controller``, else the shipped controller named after ``--robot``, else for a
    multibody robot (contact model rigid_foot) one tuned in memory (:mod:`bid_wbc.tune`), else
    "paper".  Returns (a name, a path or a loaded ControllerConfig; the lines to print on
    stderr once the run is accepted: the tuning's note and warnings)."""
    if args.controller is not None:
        return args.controller, []
    from ..resources import data_dir

    name = Path(str(args.robot)).name
    if name == "robot.toml":
        name = Path(str(args.robot)).parent.name
    try:
        if (data_dir("controllers") / f"{name}.toml").is_file():
            return name, []
    except (OSError, ValueError):
        pass
    from ..robot import load_robot

    robot = load_robot(args.robot)
    if robot.contact_model != "rigid_foot":
        return "paper", []
    from ..tune import tuned_controller

    controller, tuned = tuned_controller(robot, args.gait or "alternating")
    notes = [f"bid-wbc: no controller named after robot {robot.name}: using a tuned one "
             f"(bid-wbc tune {args.robot} --out FILE to keep and edit it)"]
    return controller, notes + [f"bid-wbc: warning: {text}" for text in tuned.warnings]


def _run_page(log: dict, mass: float, note: str | None, terrain=None) -> str:
    """The HTML page of a run; a run that cannot be drawn (it diverged beyond the viewer's
    extent) gets a page that says why, so that the run's own outcome stands."""
    from ..log import LogFormatError
    from ..viz import html_page
    from ..viz.recording import render_html

    try:
        return html_page(log, mass, note=note, terrain=terrain)
    except LogFormatError as exc:
        return render_html([], note=f"{note or 'ok'}; not drawn: {exc}")


HTML_NOTE_BYTES = 50_000_000
"""``--html``: a page estimated larger than this is announced on stderr before the run."""


def _html_size_note(html: str, scenario, robot: str) -> None:
    """One line on stderr when the ``--html`` page will exceed :data:`HTML_NOTE_BYTES`."""
    from ..viz.recording import estimate_html_bytes

    multibody = _robot_mass(robot) is not None
    size = estimate_html_bytes(scenario.n_ticks, scenario.dt, robot if multibody else None)
    if size > HTML_NOTE_BYTES:
        print(f"bid-wbc: --html {html} will be about {size / 1e6:,.0f} MB "
              f"({scenario.n_ticks * scenario.dt:,.0f} s simulated at 30 frames/s; less if the "
              "robot falls)", file=sys.stderr, flush=True)


def _on_tick(view, progress):
    """The run's per-tick callback: the live view's and the progress line's (None: neither)."""
    calls = [c.on_tick for c in (view, progress) if c is not None]
    if len(calls) <= 1:
        return calls[0] if calls else None
    first, second = calls

    def both(row):
        first(row)
        second(row)
    return both


def cmd_run(args) -> int:
    """``bid-wbc run``: check everything, run, then write the outputs whole."""
    from ..config import ControllerConfig, load_controller
    from ..run import RunOptions, simulate
    from ..validation import MAX_TICKS, Outputs, check_run

    controller, notes = _default_controller(args)
    if not isinstance(controller, ControllerConfig):
        controller = load_controller(controller)
    scenario, overrides = _scenario_from_args(args)
    tracker = "direct" if args.no_projection else ("projection" if args.no_qp else "qp")
    options = RunOptions(tracker=tracker, robot=args.robot, max_leg_length=args.max_leg_length,
                         record_plan=bool(args.view or args.html), strict_qp=args.strict_qp,
                         gait=args.gait, max_ticks=args.max_ticks or MAX_TICKS,
                         engine=args.engine)
    check_run(controller, scenario, options)
    outputs = Outputs(args.out, args.html)
    for line in notes:  # the run is accepted: what the tuned controller is
        print(line, file=sys.stderr, flush=True)
    if args.html and not args.quiet:
        _html_size_note(args.html, scenario, args.robot)
    progress = None
    if not args.quiet:
        from ..progress import RunProgress

        progress = RunProgress.for_stream(scenario.n_ticks, scenario.dt, sys.stderr)
    try:
        robot_mass = _robot_mass(args.robot)  # None: the point mass
        multibody = robot_mass is not None
        view = _LazyLiveView(robot_mass or controller.template.mass, scenario.dt,
                             args.robot if multibody else None, scenario.terrain) \
            if args.view else None
        started = time.perf_counter()
        try:
            result = simulate(controller, scenario, options,
                              on_tick=_on_tick(view, progress))
        finally:
            if progress is not None:
                progress.close()
        wall = time.perf_counter() - started
        compute = wall - (view.seconds if view is not None else 0.0)
        summary = result.summary
        summary["wall_time_s"] = wall
        summary["overrides"] = overrides
        if args.out:
            result.save(args.out, stage=outputs.stage)
        if args.html:
            mass = robot_mass or controller.template.mass
            page = _run_page(result.log, mass, _fell_note(summary), scenario.terrain)
            outputs.stage(args.html, lambda handle: handle.write(page.encode("utf-8")))
        outputs.commit()
    except BaseException:
        outputs.abort()
        raise
    if args.json:
        print(_summary_json(summary))
    else:
        _print_summary(args, controller, summary, tracker, multibody, compute)
    return EXIT_OK if summary["status"] == "ok" else EXIT_FELL


def _print_summary(args, controller, summary: dict, tracker: str, multibody: bool,
                   compute: float) -> None:
    """The two summary lines of ``bid-wbc run`` (without ``--json``)."""
    gait = args.gait or controller.template.gait
    engine = {"mujoco": "MuJoCo", "drake": "Drake"}.get(getattr(args, "engine", None) or "mujoco")
    how = f"{tracker} on {args.robot} in {engine}, {gait} gait" if multibody else tracker
    faults = _fault_note(summary.get("faults") or {})
    if faults:
        how += f", faults: {faults}"
    print(f"{summary['status']}: {summary['scenario']} with {summary['controller']} "
          f"({how}), {summary['duration']:.2f} s in {_plural(summary['ticks'], 'tick')}, "
          f"{_plural(summary['steps'], 'stance' if multibody else 'step')}, "
          f"mean speed {_fmt(summary['mean_speed'], '.2f')} m/s, "
          f"max {'ground' if multibody else 'leg'} force {_fmt(summary['max_leg_force'], '.0f')} N"
          + (f" -- {summary['reason']}" if summary["reason"] else ""))
    rate = summary["ticks"] / compute if compute > 0 else 0.0
    print(f"computed at {rate:,.0f} ticks/s"
          + (f"; wrote {args.out}/log.npz and summary.json" if args.out else "")
          + (f"; wrote {args.html}" if args.html else ""))


def _fault_note(faults: dict) -> str:
    """The summary's faults that are set, as ``name=value`` (empty without faults)."""
    from ..sim.faults import Faults

    def plain(value):  # the summary holds lists where Faults holds tuples
        return list(value) if isinstance(value, (list, tuple)) else value

    default = Faults()
    changed = [f"{name}={value}" for name, value in faults.items()
               if name != "seed" and plain(value) != plain(getattr(default, name, None))]
    if changed and faults.get("seed"):
        changed.append(f"seed={faults['seed']}")
    return " ".join(changed)
