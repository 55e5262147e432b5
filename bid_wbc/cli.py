"""The ``bid-wbc`` command line: ``run``, ``view``, ``bench``, ``reproduce``, ``sweep`` and
``sweep-report``.

The contract (README "Command line"): every option is checked, and every output path created
or refused, before any simulation starts; a user error prints one line
``bid-wbc: error: <field> = <value>: <what is allowed>`` on stderr and exits 2 with nothing
written; a run ends with its summary and exits 0 (ok) or 1 (the robot fell); Ctrl-C exits 130
and removes what the command had begun to write.  Outputs appear whole or not at all.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from pathlib import Path

from . import __version__
from .config import GAITS
from .errors import BidError

EXIT_OK, EXIT_FELL, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_CODES = ("exit status: 0 ok; 1 the robot fell (after its summary); 2 user error (one line "
              "naming the field; nothing ran, nothing written); 130 interrupted (Ctrl-C)")


class UsageError(Exception):
    """A command-line usage error (one line, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        raise UsageError(message)


# --------------------------------------------------------------------------- option values
def _floats(text: str, count: int, option: str, shown: str | None = None) -> list[float]:
    """``count`` comma-separated finite numbers; errors echo ``shown`` (default ``text``)."""
    shown = text if shown is None else shown
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != count:
        raise UsageError(f"{option} = {shown!r}: expected {count} comma-separated numbers")
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{option} = {shown!r}: values must be finite")
    return values


def parse_push(text: str):
    """``FX,FY,FZ@T0:T1`` -> ForceWindow (force [N] from T0 to T1 [s])."""
    from .sim import ForceWindow

    if "@" not in text or ":" not in text.split("@", 1)[1]:
        raise UsageError(f"--push = {text!r}: expected FX,FY,FZ@T0:T1 (newtons, seconds)")
    force_text, window = text.split("@", 1)
    force = _floats(force_text, 3, "--push", text)
    if window.count(":") != 1:
        raise UsageError(f"--push = {text!r}: expected FX,FY,FZ@T0:T1 (newtons, seconds)")
    start, end = _floats(window.replace(":", ","), 2, "--push", text)
    if start < 0 or end <= start:
        raise UsageError(f"--push = {text!r}: window needs 0 <= T0 < T1")
    return ForceWindow(tuple(force), start, end)


def _number(option: str, positive: bool = False, limit: float | None = None):
    """argparse type: a finite float (> 0 when ``positive``, |x| <= ``limit``), errors naming
    the option and echoing what was typed."""
    def convert(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise UsageError(f"{option} = {text!r}: expected a number") from None
        if not math.isfinite(value) or (positive and not value > 0):
            raise UsageError(f"{option} = {text!r}: must be a finite number"
                             + (" > 0" if positive else ""))
        if limit is not None and abs(value) > limit:
            raise UsageError(f"{option} = {text!r}: must be within [-{limit:g}, {limit:g}]")
        return value
    return convert


def _std(option: str):
    """argparse type: a standard deviation, a finite float >= 0 (errors echo what was typed)."""
    number = _number(option)

    def convert(text: str) -> float:
        value = number(text)
        if value < 0:
            raise UsageError(f"{option} = {text!r}: a standard deviation must be >= 0")
        return value
    return convert


def _count(option: str, minimum: int = 1):
    """argparse type: an integer >= ``minimum``."""
    def convert(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise UsageError(f"{option} = {text!r}: expected an integer") from None
        if value < minimum:
            raise UsageError(f"{option} = {text!r}: must be >= {minimum}")
        return value
    return convert


_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Option strings (of the parser and its sub-commands) that take a value."""
    options: set[str] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                options |= _value_options(sub)
        elif action.option_strings and action.nargs != 0:
            options.update(action.option_strings)
    return options


def join_negative_values(argv: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """``--speed -1,0`` -> ``--speed=-1,0``: argparse takes a value starting with "-" (other
    than a plain number) for an option; a value-taking option followed by a negative number is
    joined with "=" first."""
    options = _value_options(parser)
    joined: list[str] = []
    i = 0
    while i < len(argv):
        token = argv[i]
        if token in options and i + 1 < len(argv) and _NEGATIVE_VALUE.match(argv[i + 1]):
            joined.append(f"{token}={argv[i + 1]}")
            i += 2
        else:
            joined.append(token)
            i += 1
    return joined


# --------------------------------------------------------------------------- the parser
def _names(kind: str) -> str:
    """The shipped names of ``kind`` (robots, controllers, scenarios), comma-separated."""
    from .resources import data_dir

    try:
        folder = data_dir(kind)
    except (OSError, ValueError):
        return "none found"
    if kind == "robots":
        return ", ".join(sorted(p.parent.name for p in folder.glob("*/robot.toml")))
    return ", ".join(sorted(p.stem for p in folder.glob("*.toml")))


def build_parser() -> argparse.ArgumentParser:
    """The ``bid-wbc`` argument parser (errors raise :class:`UsageError`)."""
    from .scenario import MAX_SPEED, MAX_YAW_RATE
    from .validation import MAX_TICKS

    formatter = argparse.RawDescriptionHelpFormatter
    parser = _Parser(prog="bid-wbc", description="BID running: template + whole-body QP + "
                     "simulation", epilog=EXIT_CODES, formatter_class=formatter)
    parser.add_argument("--version", action="version", version=f"bid-wbc {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    run = sub.add_parser(
        "run", help="run the closed loop and print a summary", formatter_class=formatter,
        epilog=f"controllers: {_names('controllers')}\nscenarios: {_names('scenarios')}\n"
               f"robots: {_names('robots')}\n(or a path to a TOML file / robot folder)\n\n"
               "Negative values work as typed: --speed -1,0, --push -1000,0,0@2.5:2.7.\n"
               "--speed / --yaw-rate with --scenario replace only those joystick columns; "
               "without --scenario they\nrun the 'constant' scenario (that command for the "
               f"default 12 s, no push).\n\n{EXIT_CODES}")
    run.add_argument("--controller", default=None,
                     help="controller name or TOML path [the one named after --robot if "
                          "shipped (biped3d), else paper]")
    run.add_argument("--scenario", help="scenario name or TOML path [default]")
    run.add_argument("--duration", type=_number("--duration", positive=True),
                     help="override the duration [s]")
    run.add_argument("--dt", type=_number("--dt", positive=True),
                     help="control period [s] (default 0.001; 1e-6 to 0.02)")
    run.add_argument("--speed", metavar="VX,VY",
                     help=f"constant joystick velocity [m/s], heading frame, |v| <= {MAX_SPEED:g}")
    run.add_argument("--yaw-rate", type=_number("--yaw-rate", limit=MAX_YAW_RATE),
                     help=f"constant yaw rate [rad/s], |yaw rate| <= {MAX_YAW_RATE:g}")
    run.add_argument("--push", action="append", default=[], metavar="FX,FY,FZ@T0:T1",
                     help="constant force [N] from T0 to T1 [s], added to the scenario's; "
                          "repeatable")
    run.add_argument("--no-projection", action="store_true",
                     help="apply the template's leg force directly (no (29), no QP)")
    run.add_argument("--no-qp", action="store_true", help="use the projection (29) instead of the QP")
    run.add_argument("--robot", default="point_mass_biped",
                     help="robot name or robot.toml path [point_mass_biped]; a multibody robot "
                          "(contact model rigid_foot, e.g. biped3d) runs in MuJoCo")
    run.add_argument("--gait", choices=GAITS,
                     help="override the controller's template.gait: alternating single-leg "
                          "stances, or two_feet (both feet in each stance; multibody robots)")
    run.add_argument("--strict-qp", action="store_true",
                     help="end the run when the QP fails instead of applying its fallback")
    run.add_argument("--max-leg-length", type=_number("--max-leg-length", positive=True),
                     help="simulator leg-length limit [m] (default: none)")
    run.add_argument("--max-ticks", type=_count("--max-ticks"),
                     help=f"largest run accepted, duration / dt ticks [{MAX_TICKS:,}]")
    _add_fault_options(run)
    run.add_argument("--out", metavar="DIR",
                     help="write DIR/log.npz and DIR/summary.json (DIR is created)")
    run.add_argument("--view", action="store_true", help="stream the run into Meshcat in real time")
    run.add_argument("--html", metavar="FILE",
                     help="write a self-contained HTML animation of the run (in an existing folder)")
    run.add_argument("--json", action="store_true", help="print the summary as JSON")
    run.add_argument("--quiet", action="store_true",
                     help="no progress line on stderr (shown only on a terminal, once a run "
                          "takes more than 2 s) and no note of an --html page over 50 MB")

    view = sub.add_parser(
        "view", help="replay a saved log in Meshcat (serves until Ctrl-C), or write it as HTML",
        description="Replay a saved log in Meshcat: prints the URL, waits for a browser, replays, "
                    "and keeps serving until Ctrl-C (or writes --html FILE and exits).",
        epilog=EXIT_CODES, formatter_class=formatter)
    view.add_argument("log", help="path to log.npz")
    view.add_argument("--html", metavar="FILE",
                      help="write a self-contained HTML animation instead of serving")
    view.add_argument("--mass", type=_number("--mass", positive=True),
                      help="robot mass for force-arrow scaling [kg] (default: the multibody "
                           "robot's mass, 50 for the point mass)")
    view.add_argument("--robot", help="robot name or robot.toml path drawn from the log's q "
                                      "(default: the log's robot entry)")

    bench = sub.add_parser("bench", help="measure planner, QP and loop speed", epilog=EXIT_CODES)
    bench.add_argument("--json", action="store_true", help="print the results as JSON")
    bench.add_argument("--quick", action="store_true", help="fewer samples (for tests)")

    check = sub.add_parser("check-robot", help="check a robot model: Pinocchio against MuJoCo "
                           "(mass, CoM, mass matrix), frames, contact points, limits",
                           epilog=EXIT_CODES)
    check.add_argument("robot", help="robot name (robots/<name>/robot.toml) or a robot.toml path")
    check.add_argument("--configurations", type=_count("--configurations"), default=10,
                       help="configurations compared: neutral, posture, then random [10]")
    check.add_argument("--seed", type=_count("--seed", minimum=0), default=0,
                       help="seed of the random configurations [0]")

    rep = sub.add_parser("reproduce", help="regenerate the paper's figures and table",
                         epilog=EXIT_CODES)
    rep.add_argument("--out", required=True, help="output folder")
    rep.add_argument("--quick", action="store_true", help="short runs, coarse bisection")
    rep.add_argument("--docs", help="also rewrite DOCS/reproduction.md and DOCS/img/repro/ "
                                    "(with --multibody: DOCS/multibody.md, DOCS/img/multibody/)")
    rep.add_argument("--multibody", action="store_true",
                     help="the point-mass template against biped3d in MuJoCo on the same "
                          "scenarios: multibody.md, multibody.json and figures")
    rep.add_argument("--terrain", action="store_true",
                     help="the terrain scenarios (stairs, stepping stones, box jump) and the "
                          "floor fault: terrain.json and figures (with --docs: DOCS/img/terrain/)")

    swp = sub.add_parser(
        "sweep", help="run a controller over a grid / random sample of pushes and faults",
        formatter_class=formatter,
        epilog="writes DIR/results.csv (one row a run, sorted by run id) and DIR/sweep.json; "
               "a rerun with the same --out\nskips the runs already in the table. Engines: a "
               "local process pool (default), or Dask with --scheduler /\n--dask-local. Exit "
               f"status 0 when the sweep completed (whatever its rows say).\n\n{EXIT_CODES}")
    swp.add_argument("spec", help="sweep file (TOML), e.g. examples/sweeps/push_map.toml")
    swp.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    swp.add_argument("--workers", type=_count("--workers"),
                     help="local process pool size [one per core]")
    swp.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                     help="run on this Dask distributed scheduler")
    swp.add_argument("--dask-local", type=_count("--dask-local"), metavar="N",
                     help="start a local Dask cluster of N worker processes on 127.0.0.1")
    swp.add_argument("--time-budget", type=_number("--time-budget", positive=True), metavar="S",
                     help="wall-clock budget of one run [s] (default: the spec's run.time_budget, "
                          "60)")
    swp.add_argument("--controller", action="append", default=[], metavar="NAME",
                     help="run only this one of the spec's controllers (repeatable)")
    swp.add_argument("--retry-errors", action="store_true",
                     help="run again the rows whose status is error")
    swp.add_argument("--quiet", action="store_true", help="no progress bar")

    srep = sub.add_parser("sweep-report", help="survival maps, curves and DOCS/robustness.md "
                          "from sweep folders", epilog=EXIT_CODES)
    srep.add_argument("dirs", nargs="+", metavar="DIR", help="folders written by bid-wbc sweep")
    srep.add_argument("--out", required=True, metavar="DOCS",
                      help="write DOCS/robustness.md and DOCS/img/robustness/*.png")
    return parser


FAULT_OPTIONS = {  # Faults field -> its `bid-wbc run` option
    "com_pos_noise": "--com-pos-noise", "com_vel_noise": "--com-vel-noise",
    "com_pos_bias": "--com-pos-bias", "com_vel_bias": "--com-vel-bias",
    "delay_ticks": "--delay-ticks", "mass_error": "--mass-error",
    "floor_height": "--floor-height", "floor_step": "--floor-step", "seed": "--seed",
}


def _add_fault_options(run: argparse.ArgumentParser) -> None:
    """The fault-model options of ``bid-wbc run`` (:class:`bid_wbc.sim.faults.Faults`); each
    overrides the scenario's ``[faults]`` value."""
    from .sim.faults import MAX_MASS_ERROR

    group = run.add_argument_group(
        "fault models", "between plant and controller; each overrides the scenario's [faults] "
        "value (default: none)")
    group.add_argument("--com-pos-noise", type=_std("--com-pos-noise"), metavar="STD",
                       help="std of white noise on each axis of the measured CoM position [m]")
    group.add_argument("--com-vel-noise", type=_std("--com-vel-noise"), metavar="STD",
                       help="std of white noise on each axis of the measured CoM velocity [m/s]")
    group.add_argument("--com-pos-bias", metavar="X,Y,Z",
                       help="constant offset of the measured CoM position [m]")
    group.add_argument("--com-vel-bias", metavar="VX,VY,VZ",
                       help="constant offset of the measured CoM velocity [m/s]")
    group.add_argument("--delay-ticks", type=_count("--delay-ticks", minimum=0), metavar="N",
                       help="control delay: the plant applies each command N ticks late")
    group.add_argument("--mass-error", type=_number("--mass-error", limit=MAX_MASS_ERROR),
                       metavar="PCT", help="plant mass = template mass x (1 + PCT / 100), "
                                           f"|PCT| <= {MAX_MASS_ERROR:g}")
    group.add_argument("--floor-height", type=_number("--floor-height", limit=10.0), metavar="M",
                       help="unexpected floor change: from the --floor-step-th touch-down on, "
                            "the plant's floor is M above the template's [m] (point mass)")
    group.add_argument("--floor-step", type=_count("--floor-step", minimum=0), metavar="N",
                       help="the touch-down of the floor change (1: the first; 0: never)")
    group.add_argument("--seed", type=_count("--seed", minimum=0), metavar="N",
                       help="seed of the noise [the scenario's, else 0]")


def _faults_from_args(args, scenario):
    """The scenario with the fault options applied, and those options as given (for the
    summary's ``overrides``); a bad value is a UsageError naming the option."""
    from dataclasses import replace

    from .errors import ConfigError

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


# --------------------------------------------------------------------------- run
def _scenario_from_args(args):
    """The scenario with the command line's overrides, and those overrides (for the summary).

    ``--speed`` / ``--yaw-rate`` replace only their columns of a ``--scenario``'s joystick
    schedule; without ``--scenario`` they select the "constant" scenario (that command for the
    default duration, no push).  ``--push`` windows are added to the scenario's.
    """
    from .scenario import MAX_SPEED, JoystickSchedule, check_push_windows, load_scenario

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


def _robot_mass(name_or_path) -> float | None:
    """Mass [kg] of a multibody robot (a log's or ``--robot``), None for the point mass."""
    from .robot import load_robot

    robot = load_robot(name_or_path)
    return robot.mass if robot.contact_model == "rigid_foot" else None


class _LazyLiveView:
    """``--view``: starts Meshcat and the live view at the first tick, so that a run whose
    setup fails (bad robot, mass mismatch, ...) starts no server and prints only its error.
    ``seconds`` is the wall-clock time spent in the viewer (waiting for a browser, real-time
    pacing, drawing), which the printed compute rate leaves out."""

    def __init__(self, mass: float, dt: float, robot: str, terrain=None):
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
            from .viz import LiveView, start_server

            # the robot's own mass scales the force arrows of a multibody run (1 m per weight)
            mass = _robot_mass(self.robot) if "q" in row else None
            vis, url = start_server()
            print(f"Meshcat viewer: {url}", flush=True)
            print("waiting for a browser to open the viewer...", flush=True)
            self._view = LiveView(vis, mass=mass or self.mass, dt=self.dt, wait=True,
                                  robot=self.robot if "q" in row else None,
                                  terrain=self.terrain)
        self._view.on_tick(row)


def _default_controller(args) -> str:
    """``--controller``, else the shipped controller named after ``--robot``, else "paper"."""
    if args.controller is not None:
        return args.controller
    from .resources import data_dir

    name = Path(str(args.robot)).name
    try:
        if (data_dir("controllers") / f"{name}.toml").is_file():
            return name
    except (OSError, ValueError):
        pass
    return "paper"


def _plural(count: int, word: str) -> str:
    """``1 step``, ``2 steps``."""
    return f"{count} {word}" + ("" if count == 1 else "s")


def _fmt(value, spec: str) -> str:
    """``value`` formatted with ``spec``; "n/a" for None (a summary's non-finite number)."""
    return "n/a" if value is None else format(value, spec)


def _summary_json(summary: dict) -> str:
    """The summary as strict JSON (no NaN or Infinity)."""
    return json.dumps(summary, indent=2, allow_nan=False)


def _fell_note(summary: dict) -> str | None:
    """The HTML note of a fallen run ("fell: <reason>"), None for a run that ended ok."""
    if summary.get("status") == "fell":
        return f"fell: {summary.get('reason') or 'no reason recorded'}"
    return None


def _run_page(log: dict, mass: float, note: str | None, terrain=None) -> str:
    """The HTML page of a run; a run that cannot be drawn (it diverged beyond the viewer's
    extent) gets a page that says why, so that the run's own outcome stands."""
    from .log import LogFormatError
    from .viz import html_page
    from .viz.recording import render_html

    try:
        return html_page(log, mass, note=note, terrain=terrain)
    except LogFormatError as exc:
        return render_html([], note=f"{note or 'ok'}; not drawn: {exc}")


HTML_NOTE_BYTES = 50_000_000
"""``--html``: a page estimated larger than this is announced on stderr before the run."""


def _html_size_note(html: str, scenario, robot: str) -> None:
    """One line on stderr when the ``--html`` page will exceed :data:`HTML_NOTE_BYTES`."""
    from .viz.recording import estimate_html_bytes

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
    import numpy as np

    from .config import load_controller
    from .run import RunOptions, simulate
    from .validation import MAX_TICKS, Outputs, check_run

    controller = load_controller(_default_controller(args))
    scenario, overrides = _scenario_from_args(args)
    tracker = "direct" if args.no_projection else ("projection" if args.no_qp else "qp")
    options = RunOptions(tracker=tracker, robot=args.robot, max_leg_length=args.max_leg_length,
                         record_plan=bool(args.view or args.html), strict_qp=args.strict_qp,
                         gait=args.gait, max_ticks=args.max_ticks or MAX_TICKS)
    check_run(controller, scenario, options)
    outputs = Outputs(args.out, args.html)
    if args.html and not args.quiet:
        _html_size_note(args.html, scenario, args.robot)
    progress = None
    if not args.quiet:
        from .progress import RunProgress

        progress = RunProgress.for_stream(scenario.n_ticks, scenario.dt, sys.stderr)
    try:
        view = _LazyLiveView(controller.template.mass, scenario.dt, args.robot,
                             scenario.terrain) \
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
        multibody = "q" in result.log
        if args.out:
            out = Path(args.out)
            outputs.stage(out / "log.npz", lambda handle: np.savez_compressed(handle, **result.log))
            text = _summary_json(summary) + "\n"
            outputs.stage(out / "summary.json", lambda handle: handle.write(text.encode()))
        if args.html:
            mass = (_robot_mass(args.robot) if multibody else None) or controller.template.mass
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
    how = f"{tracker} on {args.robot} in MuJoCo, {gait} gait" if multibody else tracker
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
    from .sim.faults import Faults

    def plain(value):  # the summary holds lists where Faults holds tuples
        return list(value) if isinstance(value, (list, tuple)) else value

    default = Faults()
    changed = [f"{name}={value}" for name, value in faults.items()
               if name != "seed" and plain(value) != plain(getattr(default, name, None))]
    if changed and faults.get("seed"):
        changed.append(f"seed={faults['seed']}")
    return " ".join(changed)


# --------------------------------------------------------------------------- view
def _saved_note(log_path: Path) -> str | None:
    """The fell note of the ``summary.json`` beside a log, if there is a readable one."""
    try:
        summary = json.loads((log_path.parent / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return _fell_note(summary) if isinstance(summary, dict) else None


def cmd_view(args) -> int:
    """``bid-wbc view``: validate the log, then write HTML or serve the replay until Ctrl-C."""
    from .validation import Outputs
    from .viz import html_page, load_log, replay, start_server
    from .viz.logio import check_log

    outputs = Outputs(html=args.html) if args.html is not None else None
    field = "--robot" if args.robot is not None else None
    log = load_log(Path(args.log), robot=args.robot, robot_field=field)  # archive, keys, values
    _, robot = check_log(log, args.robot, field)   # the multibody robot (None: point mass)
    mass = args.mass if args.mass is not None else (robot.mass if robot is not None else 50.0)

    if outputs is not None:
        try:
            page = html_page(log, mass, note=_saved_note(Path(args.log)), robot=robot)
            outputs.stage(args.html, lambda handle: handle.write(page.encode("utf-8")))
            outputs.commit()
        except BaseException:
            outputs.abort()
            raise
        print(f"wrote {args.html}")
        return EXIT_OK
    vis, url = start_server()
    print(f"Meshcat viewer: {url} (waiting for a browser; Ctrl-C ends)", flush=True)
    replay(log, vis, mass=mass, wait=True, robot=robot)
    print("replay done; the viewer stays up until Ctrl-C", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        return EXIT_OK


def cmd_bench(args) -> int:
    """``bid-wbc bench``."""
    from .bench import run_benchmarks

    results = run_benchmarks(quick=args.quick)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for key, value in results.items():
            print(f"{key:>24}: {value:,.1f}" if isinstance(value, float) else f"{key:>24}: {value}")
    return EXIT_OK


def cmd_reproduce(args) -> int:
    """``bid-wbc reproduce``: output folders checked first."""
    from .reproduce import reproduce
    from .validation import check_out_dir

    check_out_dir(args.out, "--out")
    if args.docs is not None:
        check_out_dir(args.docs, "--docs")
    if args.terrain:
        from .reproduce.terrain import terrain_figures

        terrain_figures(args.out, docs_dir=args.docs, quick=args.quick)
        return EXIT_OK
    if args.multibody:
        from .reproduce.multibody import compare_multibody

        compare_multibody(args.out, docs_dir=args.docs, quick=args.quick)
        return EXIT_OK
    reproduce(args.out, quick=args.quick, docs_dir=args.docs)
    return EXIT_OK


def cmd_check_robot(args) -> int:
    """``bid-wbc check-robot ROBOT``: 0 when Pinocchio and MuJoCo agree, 1 when not."""
    from .check_robot import check_robot

    report = check_robot(args.robot, configurations=args.configurations, seed=args.seed)
    for line in report.lines():
        print(line)
    return EXIT_OK if report.ok else EXIT_FELL


def cmd_sweep(args) -> int:
    """``bid-wbc sweep SPEC --out DIR``: validate everything, then run the sweep."""
    from .sweep import DaskEngine, LocalEngine, load_sweep, run_sweep
    from .validation import check_out_dir

    spec = load_sweep(args.spec)
    check_out_dir(args.out, "--out")
    chosen = [o for o, v in (("--workers", args.workers), ("--scheduler", args.scheduler),
                             ("--dask-local", args.dask_local)) if v is not None]
    if len(chosen) > 1:
        raise UsageError(f"{chosen[1]}: give one of --workers, --scheduler, --dask-local")
    if args.scheduler is not None:
        engine = DaskEngine(address=args.scheduler)
    elif args.dask_local is not None:
        engine = DaskEngine(local_workers=args.dask_local)
    else:
        engine = LocalEngine(args.workers)
    labels = {Path(c).stem if c.endswith(".toml") else c: c for c in spec.controllers}
    for name in args.controller:
        if name not in labels:
            raise UsageError(f"--controller = {name!r}: not in the sweep's controllers "
                             f"({', '.join(labels)})")
    controllers = [labels[n] for n in args.controller] or None
    result = run_sweep(spec, args.out, engine, controllers=controllers,
                       time_budget=args.time_budget, retry_errors=args.retry_errors,
                       progress=not args.quiet)
    counts = result.counts
    timing = result.info["timing"]
    rate = timing["robot_s_per_wall_s"]
    print(f"sweep: {len(result.rows)} runs in {args.out}/results.csv: {counts['ok']} ok, "
          f"{counts['fell']} fell, {counts['error']} error; ran {result.info['ran']} in "
          f"{timing['wall_s']:.1f} s" + (f" ({rate:.1f} robot-s per s)" if rate else ""))
    return EXIT_OK


def cmd_sweep_report(args) -> int:
    """``bid-wbc sweep-report DIR... --out DOCS``."""
    from .sweep.report import load_sweep_dir, write_report
    from .validation import check_out_dir

    for folder in args.dirs:
        load_sweep_dir(folder)  # every folder readable before anything is written
    check_out_dir(args.out, "--out")
    command = "bid-wbc sweep-report " + " ".join(args.dirs) + f" --out {args.out}"
    path = write_report(args.dirs, args.out, command=command)
    print(f"wrote {path}")
    return EXIT_OK


COMMANDS = {"run": cmd_run, "view": cmd_view, "bench": cmd_bench, "reproduce": cmd_reproduce,
            "check-robot": cmd_check_robot, "sweep": cmd_sweep, "sweep-report": cmd_sweep_report}


def _error(message: str) -> None:
    """Print ``bid-wbc: error: message`` as one line on stderr."""
    text = " ".join(str(message).replace("\r", "\n").split("\n")).strip()
    print(f"bid-wbc: error: {text}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status (see :data:`EXIT_CODES`)."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(join_negative_values(argv, parser))
        if args.command is None:
            raise UsageError(f"a command is required: {', '.join(COMMANDS)} (bid-wbc --help)")
        return COMMANDS[args.command](args)
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else EXIT_OK
    except (UsageError, BidError) as exc:
        _error(str(exc))
        return EXIT_USAGE
    except OSError as exc:  # e.g. a disk that fills up while writing
        where = f" ({exc.filename})" if exc.filename else ""
        _error(f"{exc.strerror or exc}{where}")
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("bid-wbc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
