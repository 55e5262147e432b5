"""The entry point of the multibody comparison, :func:`compare_multibody`: runs every scenario
(:mod:`.experiments`), measures the logs (:mod:`.metrics`), draws the figures
(:mod:`.figures`) and writes ``multibody.json`` and the page (:mod:`.report`).
"""
from __future__ import annotations

import datetime
import os
import platform
import shutil
import time
from pathlib import Path

import numpy as np

from ..common import Progress, plain, step
from ..table import write_json
from .experiments import RUNS, SCENARIOS, controllers, robot_of, run_one
from .figures import plot_biped, plot_forces, plot_paths, plot_steps
from .metrics import ANGLES_AFTER, REQUIRED_RUN_KEYS, SKIP, TRIM, fall_signs, measure, \
    stance_records
from .report import fall_note, markdown, wbc_weights, yaw_note

__all__ = ["compare_multibody"]


def compare_multibody(out_dir: str | Path, docs_dir: str | Path | None = None,
                      quick: bool = False, progress: bool = True) -> dict:
    """Run every scenario on the four runs, write figures, ``multibody.md`` and
    ``multibody.json`` into ``out_dir`` (and the page into ``docs_dir``, with the images
    copied to ``docs_dir/img/multibody/``); return the JSON dict.

    ``quick``: 3 s runs (the push at 2 s) and only the first scenario's paths and steps figures
    (for tests; not the documented numbers).
    """
    from ...robot import load_robot

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    ctrls = controllers()
    robot = load_robot("biped3d")
    limits = np.asarray(robot.torque_limits, dtype=float)
    bar = Progress(len(SCENARIOS) * (len(RUNS) + 1), enabled=progress)
    results: dict = {"scenarios": {}}
    figures: list[str] = []
    for i, spec in enumerate(SCENARIOS):
        scenario = spec.build(quick)
        runs, metrics, records = {}, {}, {}
        for key, label in RUNS:
            runs[key] = step(bar, f"{spec.key}: {label}",
                             lambda key=key: run_one(key, ctrls[key], scenario))
            params = ctrls[key].template
            metrics[key] = measure(runs[key], params, limits if key == "biped3d" else None)
            records[key] = stance_records(runs[key].log, params, params.mass)
        entry = {"title": spec.title, "description": spec.description(quick),
                 "duration_s": scenario.duration, "dt_s": scenario.dt, "runs": metrics,
                 "stances": {k: plain({n: v for n, v in r.items()
                                       if n not in ("start", "stop")}) for k, r in records.items()},
                 "figures": []}
        entry["yaw_note"] = yaw_note(ctrls["biped3d"])
        entry.update(wbc_weights(ctrls["biped3d"]))
        if runs["biped3d"].summary["status"] != "ok":
            entry["fall_note"] = fall_note(fall_signs(runs["biped3d"], records["biped3d"],
                                                      ctrls["biped3d"].template))
        t0 = spec.focus(quick)

        def draw():
            paths = [plot_paths(spec, scenario, runs, out),
                     plot_steps(spec, scenario, runs, records, out)]
            if not quick:
                paths += [plot_forces(spec, scenario, runs, t0, out),
                          plot_biped(spec, scenario, runs["biped3d"], metrics["biped3d"],
                                     robot.actuated_joints, t0, out)]
            return paths

        if not quick or i == 0:
            paths = step(bar, f"{spec.key}: figures", draw)
            entry["figures"] = [p.name for p in paths]
            figures += entry["figures"]
        else:
            bar.count += 1
        results["scenarios"][spec.key] = entry
    results["meta"] = {
        "quick": quick, "date": datetime.date.today().isoformat(),
        "wall_time_s": time.perf_counter() - started,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}, "
                   f"Python {platform.python_version()}",
        "runs": {key: {"label": label, "controller": ctrls[key].name, "robot": robot_of(key),
                       "template": {k: v for k, v in vars(ctrls[key].template).items()
                                    if k != "source"}}
                 for key, label in RUNS},
        "actuated_joints": list(robot.actuated_joints),
        "torque_limits_Nm": limits,
        "skip_stances": SKIP, "trim_ticks": TRIM, "angles_after_s": ANGLES_AFTER,
        "figures": figures,
        "required_run_keys": list(REQUIRED_RUN_KEYS),
    }
    results = plain(results)
    write_json(results, out / "multibody.json")
    (out / "multibody.md").write_text(markdown(results))
    if docs_dir is not None:
        docs = Path(docs_dir)
        images = docs / "img" / "multibody"
        images.mkdir(parents=True, exist_ok=True)
        for name in figures:
            shutil.copyfile(out / name, images / name)
        (docs / "multibody.md").write_text(markdown(results, image_prefix="img/multibody/"))
    return results
