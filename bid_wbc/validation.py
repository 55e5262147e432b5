"""The checks every entry point runs before a simulation starts, and outputs written whole.

``bid_wbc.run.simulate`` calls :func:`check_run` first, and the CLI calls it before it creates
any output; the loaders (controllers, scenarios, robots, logs) validate their own files.  So a
user error is one :class:`~bid_wbc.errors.ConfigError` naming the field, raised before any tick
runs and before anything is written.

* :func:`check_run`: the size of the run (at most ``RunOptions.max_ticks`` ticks, default
  :data:`MAX_TICKS`), the stance lasting at least two control periods, the initial CoM above
  the floor, a robot the loop can simulate and, with the QP, the ``[wbc]`` settings and the
  template mass equal to the robot's; the run's faults (scenario and options) only those the
  loop applies (no floor change in Drake).
* :class:`Outputs`: ``--out DIR`` and ``--html FILE`` checked (and ``DIR`` created) before the
  run, written to temporary files and renamed into place only when all of them are complete;
  an error or Ctrl-C removes what was staged (and ``DIR`` when it was created for this run).
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Callable

from .errors import ConfigError

MAX_TICKS = 1_000_000
"""Default cap on a run's ticks, round(duration / dt): 1000 s at 1 kHz, about 0.5 GB of log
(1.5 GB with ``--view`` / ``--html``).  Override with ``RunOptions(max_ticks=...)`` or
``bid-wbc run --max-ticks N``."""
MIN_STANCE_TICKS = 2
"""The stance (``template.stance_time``) must last at least this many control periods."""


def check_run(controller, scenario, options) -> None:
    """Raise a :class:`ConfigError` if this run cannot be simulated as asked; nothing runs.

    ``controller``: a ControllerConfig, ``scenario``: a Scenario, ``options``: RunOptions.
    """
    check_run_size(scenario, options.max_ticks)
    params = controller.template
    source = str(controller.path) if controller.path else None
    if params.stance_time < MIN_STANCE_TICKS * scenario.dt:
        raise ConfigError("template.stance_time", params.stance_time,
                          f"must last at least {MIN_STANCE_TICKS} control periods "
                          f"(dt = {scenario.dt:g} s)", source)
    if scenario.com_pos is not None and scenario.com_pos[2] < params.z_floor:
        raise ConfigError("initial.com_pos", list(scenario.com_pos),
                          f"the CoM must start at or above the floor z = {params.z_floor:g} m")
    check_robot_runs(options, controller, scenario.dt)
    check_faults(scenario, options, controller)


def check_faults(scenario, options, controller=None) -> None:
    """The run's floor change (the scenario's faults overridden by the options') and terrain
    need a plant and a template that model the ground: the floor change runs on the point mass
    and in MuJoCo with the BID template (not in Drake); the Raibert baseline runs on the flat
    floor only."""
    from .sim.faults import merge

    faults = merge(scenario.faults, options.faults)
    floor_fault = faults.floor_step >= 1 and faults.floor_height != 0.0
    terrain = scenario.terrain is not None and not scenario.terrain.is_flat
    if floor_fault and getattr(options, "engine", "mujoco") == "drake":
        raise ConfigError("faults.floor_height", faults.floor_height,
                          "the floor change runs on the point mass and in MuJoCo, not in Drake "
                          "(0 with --engine drake)")
    if controller is not None and controller.kind != "bid" and (floor_fault or terrain):
        field, value = ("terrain", scenario.terrain.kind) if terrain \
            else ("faults.floor_height", faults.floor_height)
        raise ConfigError(field, value, f"controller {controller.name!r} (the Raibert "
                          "baseline) runs on the flat floor only (no terrain, no floor change)")


def check_run_size(scenario, max_ticks: int) -> int:
    """The run's number of ticks, round(duration / dt); a ConfigError above ``max_ticks``."""
    ticks = scenario.duration / scenario.dt
    if not ticks <= max_ticks:
        raise ConfigError("duration / dt", f"{scenario.duration:g} s / {scenario.dt:g} s = "
                          f"{ticks:.3g} ticks",
                          f"at most max_ticks = {max_ticks:,} ticks (raise it with --max-ticks "
                          "or RunOptions(max_ticks=...))")
    return int(round(ticks))


def check_max_ticks(value) -> int:
    """``max_ticks``: an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError("max_ticks", value, "must be an integer >= 1")
    return value


def check_robot_runs(options, controller, dt: float | None = None) -> None:
    """The robot of ``options`` must be one the loop simulates, with a tracker and template it
    takes (:func:`bid_wbc.assembly.check_combination`, where every such rule is stated);
    ``dt``: the control period [s] (checked against the Drake plant's step)."""
    from .assembly import check_combination, run_robot

    check_combination(controller, options, run_robot(options), dt)


class Outputs:
    """Output files of one command, checked before the work and written all or nothing.

    >>> outputs = Outputs(out_dir="out", html="run.html")   # checks, creates out/
    >>> outputs.stage("out/log.npz", lambda handle: ...)     # after the run: temporary files
    >>> outputs.commit()                                     # renamed into place
    """

    def __init__(self, out_dir: str | None = None, html: str | None = None,
                 out_field: str = "--out", html_field: str = "--html"):
        self.out_dir = check_out_dir(out_dir, out_field) if out_dir is not None else None
        self.html = check_file_target(html, html_field) if html is not None else None
        if self.out_dir is not None and self.html is not None \
                and self.html.resolve().parent == self.out_dir.resolve() \
                and self.html.name in ("log.npz", "summary.json"):
            raise ConfigError(html_field, str(html), f"would overwrite {out_field}'s "
                              f"{self.html.name}")
        self._created = False
        if self.out_dir is not None and not self.out_dir.exists():
            try:
                self.out_dir.mkdir(parents=True)
            except OSError as exc:
                raise ConfigError(out_field, str(out_dir),
                                  f"cannot create the folder ({exc.strerror or exc})") from None
            self._created = True
        self._staged: list[tuple[Path, Path]] = []

    def stage(self, path: str | Path, write: Callable) -> None:
        """Write ``path``'s content now into a temporary file beside it: ``write(handle)`` gets
        the binary file object.  Nothing is visible at ``path`` until :meth:`commit`."""
        path = Path(path)
        handle, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial",
                                        dir=path.parent)
        self._staged.append((Path(temp), path))
        with os.fdopen(handle, "wb") as out:
            write(out)

    def commit(self) -> None:
        """Rename every staged file into place."""
        for temp, path in self._staged:
            os.replace(temp, path)
        self._staged = []

    def abort(self) -> None:
        """Remove the staged files, and the output folder when this command created it."""
        for temp, _ in self._staged:
            temp.unlink(missing_ok=True)
        self._staged = []
        if self._created and self.out_dir is not None:
            shutil.rmtree(self.out_dir, ignore_errors=True)
            self._created = False


def check_out_dir(value: str, field: str = "--out") -> Path:
    """An output folder: a non-empty path, an existing writable folder or one that can be
    created (no file in the way)."""
    if not str(value).strip():
        raise ConfigError(field, value, "an output folder path (empty)")
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise ConfigError(field, str(value), "exists and is not a folder")
    existing = _existing_ancestor(path)
    if not existing.is_dir():
        raise ConfigError(field, str(value), f"{existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError(field, str(value), f"{existing} is not writable")
    return path


def check_file_target(value: str, field: str) -> Path:
    """An output file: a non-empty path that is not a folder, in an existing writable folder."""
    if not str(value).strip():
        raise ConfigError(field, value, "an output file path (empty)")
    path = Path(value)
    if path.is_dir():
        raise ConfigError(field, str(value), "is a folder; give a file name, e.g. run.html")
    parent = path.parent
    if not parent.is_dir():
        what = "is a file" if parent.exists() else "does not exist"
        raise ConfigError(field, str(value), f"the folder {parent} {what}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(field, str(value), f"the folder {parent} is not writable")
    return path


def _existing_ancestor(path: Path) -> Path:
    """The nearest part of ``path`` (itself or a parent) that exists."""
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path(".")
