"""Machine-independent cost of the template: instructions per planner tick, counted by callgrind.

    python benchmarks/instructions.py          # needs valgrind (Debian: apt-get install valgrind)

Wall-clock timings on a shared VM vary by up to 2x from one run to the next; instruction counts
repeat to a few parts in a thousand, so they are the figure to compare before and after a change.
The script runs the same flight-tick loop twice (N and N + 1000 ticks) under callgrind and
reports the difference / 1000, which removes the interpreter start-up and imports.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

LOOP = """
import sys, numpy as np
from bid_wbc.config import load_controller
from bid_wbc.template import BidPlanner, Joystick
params = load_controller("paper").template
joystick = Joystick(); joystick.command((2.0, 0.0), 0.3)
planner = BidPlanner(params, 1e-3, joystick)
pos, vel = np.array([0.0, 0.0, 1.08]), np.array([2.0, 0.1, 0.5])
for _ in range(int(sys.argv[1])):
    planner.machine.flight_ticks = 0
    planner._plans.clear()  # the same state each call: count the planning, not the kept plans
    planner.{call}
"""
CALLS = {"planner_step": "step(0.0, pos, vel)", "replan_flight": "replan_flight(0.0, pos, vel)"}


def instructions(call: str, ticks: int) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "loop.py"
        script.write_text(LOOP.format(call=call))
        out = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/cg",
                              sys.executable, str(script), str(ticks)],
                             capture_output=True, text=True, check=True).stderr
    return int(re.search(r"Collected : (\d+)", out).group(1))


def main() -> int:
    if shutil.which("valgrind") is None:
        print("valgrind not found (apt-get install valgrind)", file=sys.stderr)
        return 2
    for name, call in CALLS.items():
        per_tick = (instructions(call, 1100) - instructions(call, 100)) / 1000
        print(f"{name:>14}: {per_tick / 1e3:,.0f}k instructions per call")
    return 0


if __name__ == "__main__":
    sys.exit(main())
