"""Screenshot of the running view: run the closed loop (or read a log), write the HTML recording,
open it in headless Chromium and save a PNG (default ``docs/img/running.png``).

    python examples/screenshot.py                          # default scenario, QP tracker
    python examples/screenshot.py --tracker projection --scenario fig8_joystick
    python examples/screenshot.py --log out/log.npz --time 6.2 --out shot.png

Needs Chromium (Debian: ``apt-get install -y chromium``; or set $CHROMIUM).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from bid_wbc.viz import frame_indices, load_log, write_html
from bid_wbc.viz.browser import screenshot

REPO = Path(__file__).resolve().parents[1]
FPS = 30


def run_log(scenario: str, tracker: str) -> tuple[dict, float, object]:
    """Log of a closed-loop run (with the planned CoM path), the robot mass [kg] and the
    scenario's terrain (drawn in the shot)."""
    from bid_wbc.config import load_controller
    from bid_wbc.run import RunOptions, simulate

    controller = load_controller("paper")
    result = simulate(controller, scenario, RunOptions(tracker=tracker, record_plan=True))
    if result.summary.get("status") != "ok":
        print(f"warning: run ended with {result.summary.get('status')}: {result.summary.get('reason')}",
              file=sys.stderr)
    from bid_wbc.scenario import load_scenario

    return result.log, controller.template.mass, load_scenario(scenario).terrain


def pick_time(log: dict, mass: float, gravity: float = 9.81, after: float = 4.0) -> float:
    """A frame time in steady running, in stance, with a leg force of 1.2 to 2.2 body weights."""
    indices = frame_indices(log["t"], FPS)
    stance = log["stance_leg"][indices]
    force = np.linalg.norm(log["f_leg"][indices], axis=1) / (mass * gravity)
    times = log["t"][indices] - log["t"][0]
    for i in range(len(indices)):
        if times[i] >= after and stance[i] >= 0 and 1.2 <= force[i] <= 2.2:
            return i / FPS + 1e-4   # just after the frame's key: its values, incl. visibility
    return float(times[len(times) // 2])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", type=Path, help="a log.npz (default: run the closed loop)")
    parser.add_argument("--mass", type=float, default=50.0, help="robot mass for --log [kg]")
    parser.add_argument("--scenario", default="default", help="scenario of the run (examples/scenarios)")
    parser.add_argument("--tracker", default="qp", choices=("qp", "projection", "direct"))
    parser.add_argument("--time", type=float, help="time of the shot [s] (default: a mid-stance frame)")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "img" / "running.png")
    parser.add_argument("--html", type=Path, help="also keep the HTML recording here")
    parser.add_argument("--size", default="1024x768", help="WIDTHxHEIGHT in pixels")
    args = parser.parse_args(argv)

    if args.log is not None:
        log, mass, terrain = load_log(args.log), args.mass, None
    else:
        log, mass, terrain = run_log(args.scenario, args.tracker)
    width, height = (int(v) for v in args.size.lower().split("x"))
    shot_time = args.time if args.time is not None else pick_time(log, mass)
    with tempfile.TemporaryDirectory() as tmp:
        html = write_html(log, args.html or Path(tmp) / "running.html", mass, fps=FPS,
                          terrain=terrain)
        png = screenshot(html, args.out, time=shot_time, size=(width, height))
    print(f"wrote {png} (t = {shot_time:.2f} s)" + (f" and {html}" if args.html else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
