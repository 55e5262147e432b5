"""``run_sweep``: plan the runs, skip those already in ``DIR/results.csv``, execute the rest on
an engine, write the table and ``DIR/sweep.json``.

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


def _check_out(out: Path, spec: SweepSpec) -> None:
    """``out`` is a folder (created) that holds no other sweep."""
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", str(out), "is a file, not a folder")
    meta = out / "sweep.json"
    if meta.is_file():
        try:
            old = json.loads(meta.read_text(encoding="utf-8")).get("fingerprint")
        except (OSError, ValueError, AttributeError):
            old = None
        if old is not None and old != spec.fingerprint():
            raise ConfigError("--out", str(out), "holds the results of another sweep (its "
                              "sweep.json differs in what the runs are); use a new folder")
    out.mkdir(parents=True, exist_ok=True)


def run_sweep(spec: SweepSpec, out: str | Path, engine=None, *, controllers=None,
              time_budget: float | None = None, retry_errors: bool = False, run_fn=execute,
              progress: bool = True) -> SweepResult:
    """Run the sweep into ``out`` (created) and return its table.

    ``engine``: a :class:`LocalEngine` (default, one worker per core) or
    :class:`~bid_wbc.sweep.engines.DaskEngine`; ``controllers``: run only these of the spec's
    (names); ``time_budget`` [s]: per run, overrides ``run.time_budget``; ``retry_errors``:
    run again the rows of a previous run of this sweep whose status is "error" (others are
    kept); ``run_fn``: the function a worker runs per task (tests wrap it).
    """
    out = Path(out)
    engine = engine or LocalEngine()
    if controllers:
        unknown = [c for c in controllers if c not in spec.controllers]
        if unknown:
            raise ConfigError("--controller", unknown[0],
                              f"not in the sweep's controllers: {', '.join(spec.controllers)}")
    engine.check()
    _check_out(out, spec)
    tasks = spec.tasks(tuple(controllers) if controllers else None, time_budget)
    planned = {t.run_id for t in tasks}
    table = out / "results.csv"
    done = {k: v for k, v in read_rows(table, spec).items() if k in planned}
    if retry_errors:
        done = {k: v for k, v in done.items() if v["status"] != "error"}
    todo = [t for t in tasks if t.run_id not in done]
    rows = dict(done)
    write_table(table, spec, rows)  # drops cut-off lines and rows of other plans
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
    info = {
        "bid_wbc": __version__, "fingerprint": spec.fingerprint(), "spec": spec.to_dict(),
        "controllers_run": list(controllers) if controllers else list(spec.controllers),
        "engine": engine.describe(), "finished_utc": datetime.now(timezone.utc).isoformat(
            timespec="seconds"), "host": platform.node(),
        "runs": len(tasks), "skipped": len(done), "ran": len(todo), "counts": counts,
        "timing": {"wall_s": wall, "simulated_s": sim_seconds,
                   "robot_s_per_wall_s": sim_seconds / wall if wall > 0 and todo else None,
                   "worker_s_by_status": dict(wall_by_status)},
    }
    tmp = out / "sweep.json.tmp"
    tmp.write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    tmp.replace(out / "sweep.json")
    return SweepResult(out, rows, counts, info)
