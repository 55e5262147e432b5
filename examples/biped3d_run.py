"""Running with the 50 kg multibody biped robots/biped3d in MuJoCo: accelerate to 2 m/s, take a
lateral push, turn.

    python examples/biped3d_run.py [--view] [--html run.html] [--duration 12] [--push 50]

The BID template plans the CoM force and the foot targets from the measured CoM state, the
whole-body QP (Pinocchio + ProxQP, controller ``biped3d``) turns them into joint torques, MuJoCo
simulates the robot.  Prints the touch-down errors, the torso's tilt and heading error, and the
speed.  ``--view`` streams the run into Meshcat at real-time speed (prints the URL and waits for
a browser); ``--html FILE`` writes a self-contained HTML animation.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario
from bid_wbc.sim import ForceWindow

ROBOT = "biped3d"
# [t s, vx m/s, vy m/s, yaw rate rad/s]: accelerate, then turn left (as the default scenario)
KEYFRAMES = [[0.0, 0.0, 0.0, 0.0], [3.0, 2.0, 0.0, 0.0], [5.0, 2.0, 0.0, 0.0],
             [5.5, 2.0, 0.0, 0.5], [8.0, 2.0, 0.0, 0.5], [8.5, 2.0, 0.0, 0.0]]


def scenario(duration: float, push: float) -> Scenario:
    """The joystick schedule above and a lateral push of ``push`` [N] from 4.0 s to 4.3 s, at
    2 m/s before the turn.  (The default scenario's push comes after the turn, when it points
    along the heading: the dead-beat template then asks for a step further ahead than the
    biped's legs reach, and it falls.)"""
    pushes = (ForceWindow((0.0, push, 0.0), 4.0, 4.3),) if push and duration > 4.0 else ()
    return Scenario(duration=duration, joystick=JoystickSchedule(np.array(KEYFRAMES)),
                    pushes=pushes, name="biped3d_run")


def report(log: dict) -> str:
    """Touch-down error, tilt, heading error and speed, from the log's raw fields."""
    stance = np.flatnonzero(np.diff(log["phase"].astype(int)) == 1) + 1
    td = np.linalg.norm(log["com_pos"][stance, :2] - log["com_td_target"][stance - 1, :2], axis=1)
    q = log["q"]
    qx, qy, qz, qw = q[:, 3], q[:, 4], q[:, 5], q[:, 6]
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (qx * qx + qy * qy), -1.0, 1.0)))
    yaw = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    heading = np.angle(np.exp(1j * (yaw - log["joystick_yaw"])))
    speed = np.linalg.norm(log["com_vel"][:, :2], axis=1)
    later = log["t"] >= min(2.0, 0.5 * log["t"][-1])  # after the start from rest
    td = td[2:] if len(td) > 2 else td  # the first two land from the drop
    if not len(td):
        return f"{len(stance)} stances"
    return (f"{len(stance)} stances; touch-down error {100 * td.mean():.1f} cm mean, "
            f"{100 * td.max():.1f} cm max; tilt <= {tilt[later].max():.1f} deg; heading "
            f"error <= {np.abs(heading[later]).max():.2f} rad; speed {speed[-1000:].mean():.2f} m/s "
            "over the last second")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=12.0, help="run length [s]")
    parser.add_argument("--push", type=float, default=50.0,
                        help="lateral push from 4.0 s to 4.3 s [N] (0: none)")
    parser.add_argument("--view", action="store_true", help="live Meshcat view (real time)")
    parser.add_argument("--html", help="write a self-contained HTML recording")
    args = parser.parse_args(argv)

    on_tick = None
    if args.view:
        from bid_wbc.viz import LiveView, start_server

        vis, url = start_server()
        print(f"Meshcat viewer: {url} (waiting for a browser)", flush=True)
        on_tick = LiveView(vis, mass=50.0, dt=0.001, wait=True, robot=ROBOT).on_tick
    options = RunOptions(robot=ROBOT, record_plan=bool(args.view or args.html))
    result = simulate("biped3d", scenario(args.duration, args.push), options, on_tick=on_tick)
    print(f"{result.summary['status']} {result.summary['reason']}".strip())
    print(report(result.log))
    if args.html:
        from bid_wbc.viz import write_html

        print(f"wrote {write_html(result.log, args.html, mass=50.0)}")
    return 0 if result.summary["status"] == "ok" else 1


if __name__ == "__main__":
    sys.exit(main())
