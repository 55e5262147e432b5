"""The placement-gain sweep behind controllers/raibert.toml, and the Raibert baseline against BID.

    python benchmarks/raibert_sweep.py            # both tables (about a minute on one core)
    python benchmarks/raibert_sweep.py --sweep    # the gain sweep only
    python benchmarks/raibert_sweep.py --compare  # Raibert against BID only

Everything is measured from the logs (projection tracker, dt = 1 ms), independently of the
controllers' own predictions:

* the *speed steps* scenario (0 -> 1 -> 2 -> 3 m/s every 3 s, step joystick): the forward
  (heading-frame) CoM velocity at each touch-down; ``settle`` is the number of touch-downs
  after a step until it stays within 0.1 m/s of the command, ``ss err`` the mean of
  |v_TD - v_cmd| / v_cmd over the last three touch-downs of each plateau;
* the *default* scenario (accelerate to 2 m/s, turn at 0.5 rad/s, 150 N lateral push
  9.5-9.8 s): survival, the RMS apex error (force-free flights after 1 s), and the mean forward
  speed error over 4-5 s (straight at 2 m/s) and over 11-12 s (after the push);
* the comparison adds constant-speed runs (0 and 1 m/s, 12 s) and for each controller the apex
  error, the lateral sway at touch-down, the forward speed error (mean over 6-12 s; default:
  4-5 s), the largest distance of the CoM from the joystick's nominal path, the touch-down
  error against the controller's own ``com_td_target`` (median and largest after 1 s) and the
  peak leg force (over the run and after 3 s).
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace

import numpy as np

from bid_wbc.analysis import flight_apexes, phase_intervals
from bid_wbc.config import load_controller
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario, load_scenario

GAINS = (0.06, 0.10, 0.14, 0.16, 0.18, 0.20, 0.22, 0.26)
G = 9.81
STEPS = Scenario(duration=12.0, joystick=JoystickSchedule(
    np.array([[0.0, 0.0, 0.0, 0.0], [3.0, 1.0, 0.0, 0.0], [6.0, 2.0, 0.0, 0.0],
              [9.0, 3.0, 0.0, 0.0]]), "step"), pushes=(), name="speed_steps")


def raibert(gain: float | None = None):
    controller = load_controller("raibert")
    if gain is None:
        return controller
    return replace(controller, raibert=replace(controller.raibert, placement_gain=gain))


def touchdowns(log: dict) -> np.ndarray:
    """First stance tick of each stance (not the first tick of the run)."""
    return np.array([a for a, _ in phase_intervals(log["phase"], 1) if a > 0], dtype=int)


def forward(log: dict, ticks) -> np.ndarray:
    """Heading-frame forward CoM velocity at ``ticks``."""
    yaw = log["joystick_yaw"][ticks]
    vel = log["com_vel"][ticks]
    return np.cos(yaw) * vel[:, 0] + np.sin(yaw) * vel[:, 1]


def mean_forward_error(log: dict, t0: float, t1: float) -> float:
    """|mean forward velocity - mean command| over [t0, t1) [m/s]."""
    k = (log["t"] >= t0) & (log["t"] < t1)
    return abs(float(forward(log, np.flatnonzero(k)).mean() - log["cmd_vel"][k, 0].mean()))


def apex_rms(log: dict, t0: float = 1.0) -> float:
    starts = [a for a, _ in phase_intervals(log["phase"], 0) if a > 0]
    apexes = flight_apexes(log, G)
    times = [log["t"][a] for a in starts
             if not np.any(log["f_ext"][a:a + 1] != 0.0)][-len(apexes):] if len(apexes) else []
    errors = [h - 1.1 for h, t in zip(apexes, times) if t >= t0]
    return float(np.sqrt(np.mean(np.square(errors)))) if errors else math.nan


def step_metrics(log: dict) -> tuple[list[int], list[float]]:
    tds = touchdowns(log)
    t = log["t"][tds]
    v = forward(log, tds)
    settle, steady = [], []
    for t0, t1, cmd in ((3.0, 6.0, 1.0), (6.0, 9.0, 2.0), (9.0, 12.0, 3.0)):
        inside = (t > t0) & (t < t1)
        err = np.abs(v[inside] - cmd)
        ok = err < 0.1
        # touch-downs until the error stays below 0.1 m/s
        n = next((i for i in range(len(ok)) if ok[i:].all()), len(ok))
        settle.append(n if ok.any() else -1)
        steady.append(float(np.mean(err[-3:]) / cmd))
    return settle, steady


def sweep() -> None:
    print("| k_v [s] | speed steps: touch-downs to settle (1, 2, 3 m/s) | steady error (1, 2, 3 m/s) "
          "| default: status | apex RMS [cm] | speed error 4-5 s / 11-12 s [m/s] |")
    print("|---|---|---|---|---|---|")
    for gain in GAINS:
        steps = simulate(raibert(gain), STEPS, RunOptions(tracker="projection"))
        default = simulate(raibert(gain), "default", RunOptions(tracker="projection"))
        settle, steady = step_metrics(steps.log) if steps.summary["status"] == "ok" else ([], [])
        d = default.log
        ok = default.summary["status"] == "ok"
        print(f"| {gain:.2f} | {', '.join(map(str, settle)) or steps.summary['reason']} | "
              f"{', '.join(f'{100 * s:.1f} %' for s in steady)} | {default.summary['status']} | "
              f"{100 * apex_rms(d):.1f} | "
              + (f"{mean_forward_error(d, 4.0, 5.0):.3f} / {mean_forward_error(d, 11.0, 12.0):.3f} |"
                 if ok else f"{default.summary['reason']} |"), flush=True)


def td_errors(log: dict) -> np.ndarray:
    """|CoM at the first stance tick - com_td_target logged the tick before| [m] (after 1 s)."""
    tds = touchdowns(log)
    tds = tds[log["t"][tds] > 1.0]
    return np.linalg.norm(log["com_pos"][tds] - log["com_td_target"][tds - 1], axis=1)


def sway(log: dict) -> float:
    """Half the mean lateral distance between consecutive touch-downs after 3 s [m], measured
    as the CoM's lateral offset from the joystick's nominal path (heading frame)."""
    tds = touchdowns(log)
    tds = tds[log["t"][tds] > 3.0]
    yaw = log["joystick_yaw"][tds]
    d = log["com_pos"][tds, :2] - log["joystick_pos"][tds]
    lateral = -np.sin(yaw) * d[:, 0] + np.cos(yaw) * d[:, 1]
    return float(np.mean(np.abs(np.diff(lateral))) / 2.0)


def peak_force(log: dict, t0: float = 3.0) -> float:
    """Largest leg force after ``t0`` [N]."""
    return float(np.linalg.norm(log["f_leg"][log["t"] >= t0], axis=1).max())


def path_drift(log: dict) -> float:
    """Largest distance of the CoM from the joystick's nominal path over the run [m]."""
    return float(np.max(np.linalg.norm(log["com_pos"][:, :2] - log["joystick_pos"], axis=1)))


def compare() -> None:
    print("| run | controller | status | apex RMS [mm] | sway at TD [m] | speed error [%] "
          "| drift from path [m] | TD error vs com_td_target [mm] | peak leg force [N] (after 3 s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    runs = [("hop in place", Scenario(duration=12.0, joystick=JoystickSchedule.constant(0, 0, 0),
                                      pushes=(), name="in_place"), None),
            ("1 m/s", Scenario(duration=12.0, joystick=JoystickSchedule.constant(1, 0, 0),
                               pushes=(), name="1mps"), (6.0, 12.0)),
            ("2 m/s", Scenario(duration=12.0, joystick=JoystickSchedule.constant(2, 0, 0),
                               pushes=(), name="2mps"), (6.0, 12.0)),
            ("default", load_scenario("default"), (4.0, 5.0))]
    for title, scenario, window in runs:
        for name in ("paper", "raibert"):
            result = simulate(name, scenario, RunOptions(tracker="projection"))
            log = result.log
            speed = "-"
            if window is not None:
                cmd = log["cmd_vel"][(log["t"] >= window[0]) & (log["t"] < window[1]), 0].mean()
                speed = f"{100 * mean_forward_error(log, *window) / cmd:.1f}"
            td = td_errors(log)
            print(f"| {title} | {name} | {result.summary['status']} | {1000 * apex_rms(log):.1f} | "
                  f"{sway(log):.3f} | {speed} | {path_drift(log):.2f} | "
                  f"{1000 * np.median(td):.1f} (max {1000 * td.max():.1f}) | "
                  f"{result.summary['max_leg_force']:.0f} ({peak_force(log):.0f}) |", flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", action="store_true", help="the gain sweep only")
    parser.add_argument("--compare", action="store_true", help="Raibert against BID only")
    args = parser.parse_args(argv)
    both = not (args.sweep or args.compare)
    if args.sweep or both:
        sweep()
    if args.compare or both:
        compare()
    return 0


if __name__ == "__main__":
    sys.exit(main())
