"""Sweep throughput: simulated robot-seconds per wall-second of the point-mass pipeline
(projection tracker, the paper's controller), on the local process pool with 1 and 2 workers,
and a profile of one run.

    python benchmarks/bench_sweep.py [--runs 48] [--profile] [--dask]

The sweep is the first ``--runs`` points of ``examples/sweeps/push_map.toml`` (3.4-3.9 s runs,
some falling), written to a temporary folder.  The rate counts the seconds the robots were
simulated (a fallen run counts until its fall) over the wall time of the whole sweep (worker
start-up, reference runs and table writing included).  "workers busy" is the time the
workers spent in runs over workers x wall time: near 100 % the pool keeps every worker fed, and
a rate that does not double with 2 workers comes from runs slowed by a shared core (the mean
wall time per run grows).
"""
from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from bid_wbc.sweep import DaskEngine, LocalEngine, load_sweep, run_sweep
from bid_wbc.sweep.runner import execute

SPEC = Path(__file__).resolve().parents[1] / "examples" / "sweeps" / "push_map.toml"


def throughput(engine, runs: int) -> dict:
    spec = load_sweep(SPEC)
    tasks = spec.tasks()[:runs]
    with tempfile.TemporaryDirectory() as tmp:
        from bid_wbc.sweep.results import Appender, make_row  # noqa: F401  (same path as the CLI)

        started = time.perf_counter()
        sim = busy = 0.0
        for _task, outcome in engine.map(tasks):
            sim += float(outcome.get("sim_time") or 0.0)
            busy += float(outcome.get("wall_time") or 0.0)
        wall = time.perf_counter() - started
    workers = getattr(engine, "workers", None) or getattr(engine, "local_workers", 1)
    return {"engine": engine.describe(), "runs": len(tasks), "wall_s": wall, "simulated_s": sim,
            "robot_s_per_wall_s": sim / wall, "run_s_mean": busy / len(tasks),
            "occupancy": busy / (workers * wall)}


def profile_one() -> str:
    """cProfile of one 3.6 s run (a 300 N push at touch-down 4), grouped by module."""
    spec = load_sweep(SPEC)
    task = next(t for t in spec.tasks() if t.params["push_force"] == 300.0)
    execute(task)  # the reference run is cached: the profile is the run itself
    profiler = cProfile.Profile()
    started = time.perf_counter()
    profiler.enable()
    outcome = execute(task)
    profiler.disable()
    wall = time.perf_counter() - started
    stats = pstats.Stats(profiler)
    by_module: dict[str, float] = {}
    for (filename, _line, _name), (_cc, _nc, tottime, _ct, _callers) in stats.stats.items():
        key = filename.split("bid_wbc/")[-1] if "bid_wbc/" in filename else (
            "numpy" if "numpy" in filename else "python / builtins")
        by_module[key] = by_module.get(key, 0.0) + tottime
    total = sum(by_module.values())
    lines = [f"one run: {outcome['sim_time']:.2f} s simulated, {wall:.2f} s wall under cProfile "
             f"({outcome['sim_time'] / wall:.1f} robot-s per s profiled)"]
    for key, seconds in sorted(by_module.items(), key=lambda kv: -kv[1])[:12]:
        lines.append(f"  {100 * seconds / total:5.1f} %  {key}")
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("cumulative").print_stats(18)
    return "\n".join(lines) + "\n" + text.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=48)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--dask", action="store_true", help="also a 2-worker local Dask cluster")
    args = parser.parse_args()
    results = [throughput(LocalEngine(1), args.runs), throughput(LocalEngine(2), args.runs)]
    if args.dask:
        results.append(throughput(DaskEngine(local_workers=2), args.runs))
    for r in results:
        print(f"{json.dumps(r['engine']):>40}: {r['runs']} runs, {r['simulated_s']:.1f} robot-s "
              f"in {r['wall_s']:.1f} s = {r['robot_s_per_wall_s']:.2f} robot-s per s; "
              f"{r['run_s_mean']:.2f} s wall per run, workers busy {100 * r['occupancy']:.0f} %")
    print(f"2 workers / 1 worker: {results[1]['robot_s_per_wall_s'] / results[0]['robot_s_per_wall_s']:.2f}x")
    if args.profile:
        print(profile_one())


if __name__ == "__main__":
    main()
