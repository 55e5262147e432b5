"""The ``bid-wbc`` argument parser and the checks of option values (one line on a bad one)."""
from __future__ import annotations

import argparse
import math
import re

from .. import __version__
from ..config import GAITS
from .common import EXIT_CODES, UsageError

class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors; it records the option strings that take a value (of the
    parser and its sub-commands, which are built with this class too) for
    :func:`join_negative_values`."""

    value_options: set[str] = set()

    def add_argument(self, *args, **kwargs):
        action = super().add_argument(*args, **kwargs)
        if action.option_strings and action.nargs != 0:
            _Parser.value_options.update(action.option_strings)
        return action

    def error(self, message: str):  # one line, no usage dump
        raise UsageError(message)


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
    from ..sim import ForceWindow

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


def join_negative_values(argv: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """``--speed -1,0`` -> ``--speed=-1,0``: argparse takes a value starting with "-" (other
    than a plain number) for an option; a value-taking option followed by a negative number is
    joined with "=" first."""
    options = _Parser.value_options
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


def _names(kind: str) -> str:
    """The shipped names of ``kind`` (robots, controllers, scenarios), comma-separated."""
    from ..resources import data_dir

    try:
        folder = data_dir(kind)
    except (OSError, ValueError):
        return "none found"
    if kind == "robots":
        return ", ".join(sorted(p.parent.name for p in folder.glob("*/robot.toml")))
    return ", ".join(sorted(p.stem for p in folder.glob("*.toml")))


def build_parser() -> argparse.ArgumentParser:
    """The ``bid-wbc`` argument parser (errors raise :class:`UsageError`)."""
    from ..scenario import MAX_SPEED, MAX_YAW_RATE
    from ..validation import MAX_TICKS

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
                          "shipped (biped3d), else a tuned one for a multibody robot (bid-wbc "
                          "tune), else paper]")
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
    run.add_argument("--engine", choices=("mujoco", "drake"), default="mujoco",
                     help="simulator of a multibody robot [mujoco]; drake needs the drake "
                          "extra (pip install -e '.[drake]')")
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

    tune = sub.add_parser("tune", help="write a controller for a multibody robot computed "
                          "from its model (bid_wbc.tune)", epilog=EXIT_CODES)
    tune.add_argument("robot", help="robot name (robots/<name>/robot.toml) or a robot.toml path")
    tune.add_argument("--out", required=True, metavar="FILE.toml",
                      help="the controller file written (in an existing folder)")
    tune.add_argument("--gait", choices=GAITS, default="alternating",
                      help="template.gait of the controller [alternating]")
    tune.add_argument("--overrides", metavar="NAME|FILE.toml",
                      help="hand changes to tune's values, each with its reason ([[override]] "
                           "key, value or unset = true, reason; docs/robots.md); a name is the "
                           "shipped controllers/overrides/NAME.toml")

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
    from ..sim.faults import MAX_MASS_ERROR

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
