"""Alternating single-leg hops in place with the 50 kg multibody biped robots/biped3d in MuJoCo.

    python examples/biped3d_hop_alternate.py [--stances 20] [--view] [--html hop.html] [--duration S]

Left, right, left, ...: each stance is on one foot (``RunOptions(gait="alternating")``), the
other foot swings along the template's spline to its next target beside the stance foot.
Prints the stance legs, the CoM apex height after each stance, the torso tilt and how far the
robot wandered.  ``--view`` streams into Meshcat (real time); ``--html FILE`` records.
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from bid_wbc.config import load_controller
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario

ROBOT = "biped3d"


def apex_ticks(log: dict) -> list[int]:
    """Tick of the CoM apex of every complete flight that follows a stance."""
    flight = log["phase"] == 0
    ticks, k, n = [], 0, len(flight)
    while k < n:
        end = k
        while end < n and flight[end] == flight[k]:
            end += 1
        if flight[k] and k > 0:
            top = k + int(np.argmax(log["com_pos"][k:end, 2]))
            if top < n - 1:
                ticks.append(top)
        k = end
    return ticks


def cut_after_stances(log: dict, count: int) -> dict:
    """The log up to the CoM apex after stance number ``count`` (all of it if it has fewer)."""
    legs = log["stance_leg"]
    ends = np.flatnonzero((legs >= 0) & (np.r_[legs[1:], -1] != legs))
    if len(ends) < count:
        return log
    rising = np.flatnonzero(log["com_vel"][ends[count - 1]:, 2] <= 0.0)
    if len(rising) == 0:
        return log
    n = len(log["t"])
    stop = ends[count - 1] + int(rising[0]) + 1
    return {key: (value[:stop] if np.ndim(value) >= 1 and len(value) == n else value)
            for key, value in log.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stances", type=int, default=20, help="number of stances [20]")
    parser.add_argument("--duration", type=float, help="run length [s] (default: --stances)")
    parser.add_argument("--view", action="store_true", help="live Meshcat view (real time)")
    parser.add_argument("--html", help="write a self-contained HTML animation to this file")
    args = parser.parse_args(argv)

    controller = load_controller("biped3d")
    params = controller.template
    flight = 2.0 * math.sqrt(2.0 * (params.apex_height - params.touchdown_height) / params.gravity)
    duration = args.duration or args.stances * (params.stance_time + flight) + 0.2
    scenario = Scenario(duration=duration, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                        name="alternate_in_place")
    options = RunOptions(robot=ROBOT, gait="alternating", record_plan=bool(args.view or args.html))
    on_tick = None
    if args.view:
        from bid_wbc.viz import LiveView, start_server

        vis, url = start_server()
        print(f"Meshcat viewer: {url} (waiting for a browser)", flush=True)
        on_tick = LiveView(vis, params.mass, scenario.dt, wait=True, robot=ROBOT).on_tick
    result = simulate(controller, scenario, options, on_tick=on_tick)
    summary = result.summary
    # sensed touch-down comes a little before the template's planned one, so the run is a
    # bit long: keep it up to the apex after the last asked-for stance
    log = result.log if args.duration else cut_after_stances(result.log, args.stances)
    legs = log["stance_leg"]
    n_stances = int(np.count_nonzero((legs >= 0) & (np.r_[-1, legs[:-1]] != legs)))

    print(f"{summary['status']}: {n_stances} single-leg stances in "
          f"{len(log['t']) * scenario.dt:.2f} s"
          + (f" -- {summary['reason']}" if summary["reason"] else ""))
    starts = np.flatnonzero((legs >= 0) & (np.r_[-1, legs[:-1]] != legs))
    print("stance legs: " + "".join("LR"[legs[k]] for k in starts))
    tops = apex_ticks(log)
    print(f"apex heights [m] (template: {params.apex_height:g}): "
          + (" ".join(f"{log['com_pos'][k, 2]:.3f}" for k in tops) or "-"))
    qx, qy = log["q"][:, 3], log["q"][:, 4]
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (qx * qx + qy * qy), -1.0, 1.0)))
    print(f"torso tilt [deg]: max {tilt.max():.1f}, mean {tilt.mean():.1f}")
    drift = log["com_pos"][:, :2] - log["com_pos"][0, :2]
    print(f"CoM wandered at most {np.linalg.norm(drift, axis=1).max():.3f} m from its start "
          f"(lateral sway {np.ptp(log['com_pos'][:, 1]):.3f} m peak to peak)")
    if args.html:
        from bid_wbc.viz import write_html

        print(f"wrote {write_html(log, args.html, mass=params.mass)}")
    return 0 if summary["status"] == "ok" else 1


if __name__ == "__main__":
    raise SystemExit(main())
