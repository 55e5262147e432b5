"""Two-foot hopping in place with the 50 kg multibody biped robots/biped3d in MuJoCo.

    python examples/biped3d_hop.py [--hops 10] [--view] [--html hop.html] [--duration S]

Both feet are the stance of every hop (controller ``biped3d_hop``, gait ``two_feet``); the
template plans the CoM force, the whole-body QP (Pinocchio + ProxQP) turns it into joint
torques, MuJoCo simulates.
Prints the CoM apex height of each hop (the template asks for 1.1 m) and the torso tilt.
``--view`` streams the run into Meshcat at real-time speed (prints the URL and waits for a
browser); ``--html FILE`` writes a self-contained HTML animation.
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from bid_wbc.config import load_controller
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario

ROBOT = "biped3d"


def hop_period(params) -> float:
    """One stance plus the flight from touch-down height to the apex and back [s]."""
    rise = params.apex_height - params.touchdown_height
    return params.stance_time + 2.0 * math.sqrt(2.0 * rise / params.gravity)


def apexes(log: dict) -> list[tuple[float, float, int]]:
    """(t [s], CoM height [m], tick) of the apex of every flight that follows a stance."""
    flight = log["phase"] == 0
    found = []
    k, n = 0, len(flight)
    while k < n:
        if not flight[k]:
            k += 1
            continue
        end = k
        while end < n and flight[end]:
            end += 1
        if k > 0:  # the flight after a stance (the run starts at an apex, in flight)
            top = k + int(np.argmax(log["com_pos"][k:end, 2]))
            if top < n - 1:  # the CoM has come down again: a complete apex
                found.append((float(log["t"][top]), float(log["com_pos"][top, 2]), top))
        k = end
    return found


def tilt_deg(q: np.ndarray) -> np.ndarray:
    """Angle [deg] between the torso's z axis and the vertical (q[3:7] = qx, qy, qz, qw)."""
    qx, qy = q[..., 3], q[..., 4]
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (qx * qx + qy * qy), -1.0, 1.0)))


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
    parser.add_argument("--hops", type=int, default=10, help="number of hops [10]")
    parser.add_argument("--duration", type=float, help="run length [s] (default: --hops hops)")
    parser.add_argument("--view", action="store_true", help="live Meshcat view (real time)")
    parser.add_argument("--html", help="write a self-contained HTML animation to this file")
    args = parser.parse_args(argv)

    controller = load_controller("biped3d_hop")  # biped3d.toml tuned for two-foot hopping
    params = controller.template
    duration = args.duration or args.hops * hop_period(params) + 0.2
    scenario = Scenario(duration=duration, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                        name="hop_in_place")
    options = RunOptions(robot=ROBOT, gait="two_feet", record_plan=bool(args.view or args.html))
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
    log = result.log if args.duration else cut_after_stances(result.log, args.hops)
    legs = log["stance_leg"]
    n_stances = int(np.count_nonzero((legs >= 0) & (np.r_[-1, legs[:-1]] != legs)))

    print(f"{summary['status']}: {n_stances} two-foot hops in {len(log['t']) * scenario.dt:.2f} s"
          + (f" -- {summary['reason']}" if summary["reason"] else ""))
    tops = apexes(log)
    heights = " ".join(f"{z:.3f}" for _, z, _ in tops)
    print(f"apex heights [m] (template: {params.apex_height:g}): {heights or '-'}")
    tilt = tilt_deg(log["q"])
    at_apex = " ".join(f"{tilt[k]:.1f}" for _, _, k in tops)
    print(f"torso tilt [deg]: max {tilt.max():.1f}, at the apexes {at_apex or '-'}")
    drift = np.linalg.norm(log["com_pos"][-1, :2] - log["com_pos"][0, :2])
    print(f"horizontal CoM drift {drift:.3f} m")
    if args.html:
        from bid_wbc.viz import write_html

        print(f"wrote {write_html(log, args.html, mass=params.mass)}")
    return 0 if summary["status"] == "ok" else 1


if __name__ == "__main__":
    raise SystemExit(main())
