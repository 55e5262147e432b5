"""The ``bid-wbc`` command line: ``run``, ``view``, ``bench`` and ``reproduce``.

User errors (bad options, bad files, bad values) print one line ``bid-wbc: error: ...`` and
exit with status 2; a run whose robot falls exits with status 1 after its summary.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from .errors import BidError


class UsageError(Exception):
    """A command-line usage error (one line, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        raise UsageError(message)


def _floats(text: str, count: int, option: str) -> list[float]:
    parts = text.split(",")
    if len(parts) != count:
        raise UsageError(f"{option} = {text!r}: expected {count} comma-separated numbers")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise UsageError(f"{option} = {text!r}: expected {count} comma-separated numbers") from None
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{option} = {text!r}: values must be finite")
    return values


def parse_push(text: str):
    """``FX,FY,FZ@T0:T1`` -> ForceWindow (force [N] from T0 to T1 [s])."""
    from .sim import ForceWindow

    if "@" not in text or ":" not in text.split("@", 1)[1]:
        raise UsageError(f"--push = {text!r}: expected FX,FY,FZ@T0:T1 (newtons, seconds)")
    force_text, window = text.split("@", 1)
    force = _floats(force_text, 3, "--push force")
    start, end = _floats(window.replace(":", ","), 2, "--push window")
    if start < 0 or end <= start:
        raise UsageError(f"--push = {text!r}: window needs 0 <= T0 < T1")
    return ForceWindow(tuple(force), start, end)


def _number(option: str, positive: bool = False):
    """argparse type: a finite float (and > 0 when ``positive``), errors naming the option."""
    def convert(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise UsageError(f"{option} = {text!r}: expected a number") from None
        if not math.isfinite(value) or (positive and not value > 0):
            raise UsageError(f"{option} = {text!r}: must be a finite number"
                             + (" > 0" if positive else ""))
        return value
    return convert


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="bid-wbc", description="BID running: template + whole-body QP + simulation")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    run = sub.add_parser("run", help="run the closed loop and print a summary")
    run.add_argument("--controller", default=None,
                     help="controller name or TOML path [the one named after --robot if "
                          "shipped (biped3d), else paper]")
    run.add_argument("--scenario", help="scenario name or TOML path [default]")
    run.add_argument("--duration", type=_number("--duration", positive=True), help="override the duration [s]")
    run.add_argument("--dt", type=_number("--dt", positive=True), help="control period [s] (default 0.001)")
    run.add_argument("--speed", help="constant joystick velocity VX,VY [m/s], heading frame")
    run.add_argument("--yaw-rate", type=_number("--yaw-rate"), help="constant yaw rate [rad/s]")
    run.add_argument("--push", action="append", default=[], metavar="FX,FY,FZ@T0:T1",
                     help="constant force [N] from T0 to T1 [s]; repeatable")
    run.add_argument("--no-projection", action="store_true",
                     help="apply the template's leg force directly (no (29), no QP)")
    run.add_argument("--no-qp", action="store_true", help="use the projection (29) instead of the QP")
    run.add_argument("--robot", default="point_mass_biped",
                     help="robot name or robot.toml path [point_mass_biped]; a multibody robot "
                          "(contact model rigid_foot, e.g. biped3d) runs in MuJoCo")
    run.add_argument("--gait", choices=("alternating", "two_feet"),
                     help="override the controller's template.gait: alternating single-leg "
                          "stances, or two_feet (both feet in each stance; multibody robots)")
    run.add_argument("--strict-qp", action="store_true",
                     help="end the run when the QP fails instead of applying its fallback")
    run.add_argument("--max-leg-length", type=_number("--max-leg-length", positive=True),
                     help="simulator leg-length limit [m] (default: none)")
    run.add_argument("--out", help="write DIR/log.npz and DIR/summary.json")
    run.add_argument("--view", action="store_true", help="stream the run into Meshcat in real time")
    run.add_argument("--html", help="write a self-contained HTML animation of the run")
    run.add_argument("--json", action="store_true", help="print the summary as JSON")

    view = sub.add_parser("view", help="replay a saved log in Meshcat")
    view.add_argument("log", help="path to log.npz")
    view.add_argument("--html", help="write a self-contained HTML animation instead of serving")
    view.add_argument("--mass", type=_number("--mass", positive=True),
                      help="robot mass for force-arrow scaling [kg] (default: the multibody "
                           "robot's mass, 50 for the point mass)")
    view.add_argument("--robot", help="robot name or robot.toml path drawn from the log's q "
                                      "(default: the log's robot entry)")

    bench = sub.add_parser("bench", help="measure planner, QP and loop speed")
    bench.add_argument("--json", action="store_true", help="print the results as JSON")
    bench.add_argument("--quick", action="store_true", help="fewer samples (for tests)")

    rep = sub.add_parser("reproduce", help="regenerate the paper's figures and table")
    rep.add_argument("--out", required=True, help="output folder")
    rep.add_argument("--quick", action="store_true", help="short runs, coarse bisection")
    rep.add_argument("--docs", help="also rewrite DOCS/reproduction.md and DOCS/img/repro/")
    return parser


def _scenario_from_args(args):
    from .scenario import JoystickSchedule, load_scenario

    scenario = load_scenario(args.scenario or "default")
    changes = {}
    if args.speed is not None or args.yaw_rate is not None:
        vx, vy = _floats(args.speed, 2, "--speed") if args.speed is not None else (0.0, 0.0)
        changes["joystick"] = JoystickSchedule.constant(vx, vy, args.yaw_rate or 0.0)
        if args.scenario is None:
            changes["pushes"] = ()
            changes["name"] = "constant"
    if args.duration is not None:
        changes["duration"] = args.duration
    if args.dt is not None:
        changes["dt"] = args.dt
    pushes = [parse_push(p) for p in args.push]
    if pushes:
        changes["pushes"] = tuple(changes.get("pushes", scenario.pushes)) + tuple(pushes)
    return scenario.with_overrides(**changes) if changes else scenario


def _robot_mass(name_or_path) -> float | None:
    """Mass [kg] of a multibody robot (a log's or ``--robot``), None for the point mass."""
    from .robot import load_robot

    robot = load_robot(name_or_path)
    return robot.mass if robot.contact_model == "rigid_foot" else None


class _LazyLiveView:
    """``--view``: starts Meshcat and the live view at the first tick, so that a run whose
    setup fails (bad robot, mass mismatch, ...) starts no server and prints only its error."""

    def __init__(self, mass: float, dt: float, robot: str):
        self.mass, self.dt, self.robot = mass, dt, robot
        self._view = None

    def on_tick(self, row: dict) -> None:
        if self._view is None:
            from .viz import LiveView, start_server

            # the robot's own mass scales the force arrows of a multibody run (1 m per weight)
            mass = _robot_mass(self.robot) if "q" in row else None
            vis, url = start_server()
            print(f"Meshcat viewer: {url}", flush=True)
            print("waiting for a browser to open the viewer...", flush=True)
            self._view = LiveView(vis, mass=mass or self.mass, dt=self.dt, wait=True,
                                  robot=self.robot if "q" in row else None)
        self._view.on_tick(row)


def _default_controller(args) -> str:
    """``--controller``, else the shipped controller named after ``--robot``, else "paper"."""
    if args.controller is not None:
        return args.controller
    from .resources import data_dir

    name = Path(str(args.robot)).name
    if (data_dir("controllers") / f"{name}.toml").is_file():
        return name
    return "paper"


def cmd_run(args) -> int:
    from .config import load_controller
    from .run import RunOptions, simulate

    controller = load_controller(_default_controller(args))
    scenario = _scenario_from_args(args)
    tracker = "direct" if args.no_projection else ("projection" if args.no_qp else "qp")
    options = RunOptions(tracker=tracker, robot=args.robot, max_leg_length=args.max_leg_length,
                         record_plan=bool(args.view or args.html), strict_qp=args.strict_qp,
                         gait=args.gait)
    on_tick = None
    if args.view:
        on_tick = _LazyLiveView(controller.template.mass, scenario.dt, args.robot).on_tick
    started = time.perf_counter()
    result = simulate(controller, scenario, options, on_tick=on_tick)
    wall = time.perf_counter() - started
    summary = result.summary
    summary["wall_time_s"] = wall
    multibody = "q" in result.log
    if args.out:
        result.save(args.out)
    if args.html:
        from .viz import write_html

        mass = (_robot_mass(args.robot) if multibody else None) or controller.template.mass
        write_html(result.log, args.html, mass=mass)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        gait = args.gait or controller.template.gait
        how = f"{tracker} on {args.robot} in MuJoCo, {gait} gait" if multibody else tracker
        print(f"{summary['status']}: {summary['scenario']} with {summary['controller']} "
              f"({how}), {summary['duration']:.2f} s in {summary['ticks']} ticks, "
              f"{summary['steps']} {'stances' if multibody else 'steps'}, "
              f"mean speed {summary['mean_speed']:.2f} m/s, "
              f"max {'ground' if multibody else 'leg'} force {summary['max_leg_force']:.0f} N"
              + (f" -- {summary['reason']}" if summary["reason"] else ""))
        rate = summary["ticks"] / wall if wall > 0 else 0.0
        print(f"computed at {rate:,.0f} ticks/s"
              + (f"; wrote {args.out}/log.npz and summary.json" if args.out else "")
              + (f"; wrote {args.html}" if args.html else ""))
    return 0 if summary["status"] == "ok" else 1


def cmd_view(args) -> int:
    from .viz import load_log, replay, start_server, write_html
    from .viz.logio import check_log

    field = "--robot" if args.robot is not None else None
    log = load_log(Path(args.log), robot=args.robot, robot_field=field)  # keys, shapes, robot
    _, robot = check_log(log, args.robot, field)   # the multibody robot (None: point mass)
    mass = args.mass if args.mass is not None else (robot.mass if robot is not None else 50.0)

    if args.html:
        write_html(log, args.html, mass=mass, robot=robot)
        print(f"wrote {args.html}")
        return 0
    vis, url = start_server()
    print(f"Meshcat viewer: {url} (waiting for a browser; Ctrl-C ends)", flush=True)
    replay(log, vis, mass=mass, wait=True, robot=robot)
    print("replay done; the viewer stays up until Ctrl-C", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        return 0


def cmd_bench(args) -> int:
    from .bench import run_benchmarks

    results = run_benchmarks(quick=args.quick)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for key, value in results.items():
            print(f"{key:>24}: {value:,.1f}" if isinstance(value, float) else f"{key:>24}: {value}")
    return 0


def cmd_reproduce(args) -> int:
    from .reproduce import reproduce

    reproduce(args.out, quick=args.quick, docs_dir=args.docs)
    return 0


COMMANDS = {"run": cmd_run, "view": cmd_view, "bench": cmd_bench, "reproduce": cmd_reproduce}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        return COMMANDS[args.command](args)
    except (UsageError, BidError) as exc:
        print(f"bid-wbc: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. --out or --html in a folder that cannot be written
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"bid-wbc: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bid-wbc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
