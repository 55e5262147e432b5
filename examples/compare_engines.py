"""The same runs in MuJoCo and in Drake, side by side: the numbers of docs/engines.md.

    python examples/compare_engines.py                 # every run, one at a time (~6 minutes)
    python examples/compare_engines.py --only hop      # the runs whose name contains "hop"
    python examples/compare_engines.py --json out.json # also write the numbers as JSON

Each run is the ``bid-wbc run`` command printed in its row (``--engine mujoco`` or ``--engine
drake``), simulated here in this process with ``bid_wbc.run.simulate`` (the same scenario and
options the command builds); every number is measured from the log's raw fields as
tests/mb_measure.py measures them.  The runs go one at a time, alternating the engines, so that
ticks/s (simulated ticks per second of wall-clock time, controller included) and the plant's own
time per tick (its ``step``: the simulator, the torques in, the sensors out) of both engines are
measured in the same session under the same load.  Needs the drake extra.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import mb_measure as mb  # noqa: E402

from bid_wbc.run import RunOptions, simulate  # noqa: E402
from bid_wbc.scenario import JoystickSchedule, load_scenario  # noqa: E402
from bid_wbc.sim import ForceWindow  # noqa: E402

DESIGN_APEX = {"biped3d": 1.1, "g1": 0.70}
RUNS = {  # name: (robot, controller, speed, duration, push)
    "hop": ("biped3d", "biped3d_hop", 0.0, 6.0, None),
    "run_1": ("biped3d", "biped3d", 1.0, 20.0, None),
    "run_2": ("biped3d", "biped3d", 2.0, 20.0, None),
    "push_2": ("biped3d", "biped3d", 2.0, 12.0, ((0.0, 100.0, 0.0), 6.0, 6.2)),
    "g1_hop": ("g1", "g1_hop", 0.0, 6.0, None),
}


def command(name: str, engine: str) -> str:
    robot, controller, speed, duration, push = RUNS[name]
    args = ["bid-wbc run --robot", robot, "--engine", engine]
    if controller != robot:
        args += ["--controller", controller]
    args += ["--speed", f"{speed:g},0", "--duration", f"{duration:g}"]
    if push:
        (fx, fy, fz), t0, t1 = push
        args += ["--push", f"{fx:g},{fy:g},{fz:g}@{t0:g}:{t1:g}"]
    return " ".join(args)


class TimedPlant:
    """The run's plant, with the wall-clock time of its steps summed (outside the loop's
    arithmetic: nothing simulated depends on it)."""

    def __init__(self, plant):
        self.plant, self.seconds = plant, 0.0

    def step(self, command, f_ext):
        started = time.perf_counter()
        self.plant.step(command, f_ext)
        self.seconds += time.perf_counter() - started

    def __getattr__(self, name):
        return getattr(self.plant, name)


def measure(name: str, engine: str) -> dict:
    robot, controller, speed, duration, push = RUNS[name]
    scenario = load_scenario("default").with_overrides(
        joystick=JoystickSchedule.constant(speed, 0.0, 0.0), duration=duration,
        name="constant", pushes=(ForceWindow(*push),) if push else ())
    timed = []
    started = time.perf_counter()
    result = simulate(controller, scenario, RunOptions(robot=robot, engine=engine),
                      plant=lambda parts: timed.append(TimedPlant(parts.plant)) or timed[0])
    wall = time.perf_counter() - started
    log = result.log
    out = {"command": command(name, engine), "status": result.summary["status"],
           "reason": result.summary["reason"], "ticks_per_s": len(log["t"]) / wall,
           "plant_us_per_tick": 1e6 * timed[0].seconds / len(log["t"]),
           "peak_ground_force_N": float(np.linalg.norm(log["foot_force"].sum(axis=1),
                                                       axis=1).max()),
           "qp_fallbacks": int(np.count_nonzero(log["qp_status"] == 2))}
    if result.summary["status"] != "ok":
        return out
    if speed == 0.0:  # hopping in place
        heights = mb.apexes(log)[2:]
        out.update(hops=len(mb.stances(log)),
                   apex_error_max_mm=1e3 * float(np.abs(heights - DESIGN_APEX[robot]).max()),
                   apex_mean_m=float(heights.mean()),
                   slip_max_mm=1e3 * max(mb.slips(log)),
                   tilt_max_deg=float(mb.tilt_deg(log).max()),
                   drift_max_mm=1e3 * float(np.abs(log["com_pos"][:, :2]).max()))
        return out
    times, com_error, foot_error = mb.touchdown_errors(log)
    late = times >= 3.0
    after = log["t"] >= 3.0
    out.update(stances=len(mb.stances(log)),
               speed_last_10s=mb.mean_speed_last(log, 10.0),
               td_error_mean_mm=1e3 * float(com_error[late].mean()),
               td_error_max_mm=1e3 * float(com_error[late].max()),
               foot_error_max_mm=1e3 * float(foot_error[late].max()),
               slip_max_mm=1e3 * max(mb.slips(log, skip=2)),
               tilt_max_deg=float(mb.tilt_deg(log)[after].max()),
               heading_error_max=float(mb.stride_heading_errors(log, after=3.0).max()),
               force_tracking_median=float(np.median(mb.force_tracking(log))))
    if push:
        end = push[2]
        recovered = times > end + 3.0
        pushed = (log["t"] >= push[1]) & (log["t"] < end + 3.0)
        out.update(td_error_after_push_max_mm=1e3 * float(com_error[recovered].max()),
                   lateral_excursion_mm=1e3 * float(np.abs(log["com_pos"][pushed, 1]).max()),
                   tilt_after_push_max_deg=float(mb.tilt_deg(log)[pushed].max()))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", help="only the runs whose name contains this")
    parser.add_argument("--json", metavar="FILE", help="also write the numbers to FILE")
    args = parser.parse_args()
    results = {"load_average": list(os.getloadavg()), "cpus": os.cpu_count(), "runs": {}}
    for name in RUNS:
        if args.only and args.only not in name:
            continue
        for engine in ("mujoco", "drake"):
            entry = measure(name, engine)
            results["runs"][f"{name}/{engine}"] = entry
            numbers = ", ".join(f"{key} {value:.4g}" if isinstance(value, float)
                                else f"{key} {value}" for key, value in entry.items()
                                if key not in ("command", "reason"))
            print(f"{entry['command']}\n    {numbers}" + (f" -- {entry['reason']}"
                                                      if entry["reason"] else ""), flush=True)
    results["load_average_after"] = list(os.getloadavg())
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
