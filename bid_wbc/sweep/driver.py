"""``run_sweep``: plan and check the runs, skip those already in ``DIR/results.csv``, write
``DIR/sweep.json``, execute the rest on an engine, appending each row to the table.

>>> from bid_wbc.sweep import load_sweep, run_sweep
>>> result = run_sweep(load_sweep("examples/sweeps/push_map.toml"), "out/push_map")
>>> result.counts
{'ok': 101, 'fell': 43, 'error': 0}
"""
from __future__ import annotations

import json
import platform
import time
from collections import Counter
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from .. import __version__
from ..errors import ConfigError
from .checks import check_sweep
from .engines import LocalEngine
from .progress import Progress
from .results import Appender, make_row, read_rows, write_table
from .runner import execute
from .spec import SweepSpec


@dataclass
class SweepResult:
    """The table (run id -> row of text cells), status counts and timing of a sweep."""

    out: Path
    rows: dict[str, dict[str, str]]
    counts: dict[str, int]
    info: dict = field(default_factory=dict)


def _check_controllers(spec: SweepSpec, controllers) -> None:
    """``controllers`` (optional) are some of the spec's."""
    unknown = [c for c in controllers or () if c not in spec.controllers]
    if unknown:
        raise ConfigError("--controller", unknown[0],
                          f"not in the sweep's controllers: {', '.join(spec.controllers)}")


def _check_out(out: Path, spec: SweepSpec) -> bool:
    """``out`` is a folder that holds no other sweep (nothing is written); True when it holds
    this sweep's ``sweep.json`` (a rerun: its table is read)."""
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", str(out), "is a file, not a folder")
    meta, table = out / "sweep.json", out / "results.csv"
    if not meta.is_file():
        if table.exists():
            raise ConfigError("--out", str(out), "holds a results.csv but no sweep.json (not "
                              "a folder of bid-wbc sweep, or its sweep.json was removed): its "
                              "rows cannot be told to be of this sweep; use a new folder")
        return False
    try:
        old = json.loads(meta.read_text(encoding="utf-8"))["fingerprint"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigError("--out", str(out), f"its sweep.json is not readable "
                          f"({type(exc).__name__}: {exc}); use a new folder") from None
    if old != spec.fingerprint():
        raise ConfigError("--out", str(out), "holds the results of another sweep (its "
                          "sweep.json differs in what the runs are); use a new folder")
    return True


def _write_info(out: Path, info: dict) -> None:
    """``out/sweep.json``, atomically."""
    tmp = out / "sweep.json.tmp"
    tmp.write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    tmp.replace(out / "sweep.json")


def _started_info(spec: SweepSpec, engine, controllers, tasks: list, skipped: int) -> dict:
    """``sweep.json`` of a sweep that has begun (``complete`` false until it finishes)."""
    return {
        "bid_wbc": __version__, "fingerprint": spec.fingerprint(), "spec": spec.to_dict(),
        "controllers_run": list(controllers) if controllers else list(spec.controllers),
        "engine": engine.describe(), "complete": False,
        "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "host": platform.node(), "runs": len(tasks), "skipped": skipped,
        "ran": len(tasks) - skipped,
    }


def run_sweep(spec: SweepSpec, out: str | Path, engine=None, *, controllers=None,
              time_budget: float | None = None, retry_errors: bool = False, run_fn=execute,
              progress: bool = True) -> SweepResult:
    """Run the sweep into ``out`` (created) and return its table.

    ``engine``: a :class:`LocalEngine` (default, one worker per core) or
    :class:`~bid_wbc.sweep.engines.DaskEngine`; ``controllers``: run only these of the spec's
    (names); ``time_budget`` [s]: per run, overrides ``run.time_budget``; ``retry_errors``:
    run again the rows of a previous run of this sweep whose status is "error" (others are
    kept); ``run_fn``: the function a worker runs per task (tests wrap it).

    Before anything is written: the controllers, :func:`~bid_wbc.sweep.checks.check_sweep`
    (what would fail every run), the engine (a scheduler that answers), ``out`` (no other
    sweep's folder) and, on a rerun, its table (:func:`~bid_wbc.sweep.results.read_rows`);
    each fault is a ConfigError.  Then ``sweep.json`` (``complete`` false) and the table of
    the rows kept are written before the first run, each row appended as it ends, and
    ``sweep.json`` rewritten with the counts and timing at the end.
    """
    out = Path(out)
    engine = engine or LocalEngine()
    _check_controllers(spec, controllers)
    every = spec.tasks(None, time_budget)
    chosen = set(controllers or spec.controllers)
    tasks = [t for t in every if t.controller in chosen]
    check_sweep(spec, tasks)
    engine.check()
    table = out / "results.csv"
    rerun = _check_out(out, spec)
    planned = {t.run_id for t in tasks}
    done = {k: v for k, v in read_rows(table, spec, every).items() if k in planned} \
        if rerun and table.is_file() else {}
    if retry_errors:
        done = {k: v for k, v in done.items() if v["status"] != "error"}
    todo = [t for t in tasks if t.run_id not in done]
    rows = dict(done)
    out.mkdir(parents=True, exist_ok=True)
    info = _started_info(spec, engine, controllers, tasks, len(done))
    _write_info(out, info)
    write_table(table, spec, rows)  # drops a cut-off line and rows of other controllers
    started = time.perf_counter()
    bar = Progress(len(todo), skipped=len(done), enabled=progress)
    appender = Appender(table, spec)
    wall_by_status: Counter = Counter()
    sim_seconds = 0.0
    try:
        for task, outcome in engine.map(todo, run_fn):
            row = make_row(spec, task, outcome)
            rows[task.run_id] = row
            appender.add(row)
            sim_seconds += float(outcome.get("sim_time") or 0.0)
            wall_by_status[row["status"]] += float(outcome.get("wall_time") or 0.0)
            bar.update(row["status"])
    finally:
        appender.close()
        bar.close()
        write_table(table, spec, rows)
    wall = time.perf_counter() - started
    counts = {s: sum(1 for r in rows.values() if r["status"] == s) for s in ("ok", "fell", "error")}
    info.update(complete=True, finished_utc=datetime.now(timezone.utc).isoformat(
        timespec="seconds"), counts=counts, timing={
            "wall_s": wall, "simulated_s": sim_seconds,
            "robot_s_per_wall_s": sim_seconds / wall if wall > 0 and todo else None,
            "worker_s_by_status": dict(wall_by_status)})
    _write_info(out, info)
    return SweepResult(out, rows, counts, info)
