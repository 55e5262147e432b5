"""The BID template on its own: plan from a CoM state and print what it commands.

    python examples/planner_only.py

Shows the two upcoming foot targets, the previewed touch-down times and the desired leg-force
profile of the next stance (paper eq. (28) and (1)), without any simulator.
"""
from __future__ import annotations

import numpy as np

from bid_wbc.config import load_controller
from bid_wbc.template import BidPlanner, Joystick


def main() -> None:
    params = load_controller("paper").template
    joystick = Joystick(pos=[0.0, 0.0])
    joystick.command((2.0, 0.0), 0.0)  # 2 m/s forward, no turning
    planner = BidPlanner(params, dt=1e-3, joystick=joystick)
    com_pos, com_vel = np.array([0.0, 0.05, 1.1]), np.array([2.0, -0.3, 0.0])  # at the apex
    out = planner.step(0.0, com_pos, com_vel)
    first, second = out.preview
    print(f"phase {out.phase.name}, next touch-down at t = {first.t_start:.4f} s "
          f"({'left' if first.leg == 0 else 'right'} leg), the one after at {second.t_start:.4f} s")
    for name, target in zip(("next", "second"), out.foot_targets):
        print(f"  {name} foot target [m]: {np.round(target, 4)}")
    print("desired leg force of the next stance (t_s [s], F_leg [N]):")
    gravity = np.array([0.0, 0.0, -params.gravity])
    for t_s in np.linspace(0.0, params.stance_time, 7):
        f_leg = params.mass * (first.com_acceleration(t_s) - gravity)  # (28), (1)
        print(f"  {t_s:.3f}  {np.round(f_leg, 1)}")


if __name__ == "__main__":
    main()
