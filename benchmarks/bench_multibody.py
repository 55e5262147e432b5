"""Timing of the whole-body control tick and the closed loop of the multibody biped biped3d, each
beside its references measured in the same run.

    python benchmarks/bench_multibody.py [PASSES]      # default 3

The tick (Pinocchio update ``MultibodyController.observe(q, v)`` + ``solve(FootCommand)``) is
timed on the ticks of a 2 s two-foot and a 2 s alternating hop-in-place run, replayed in order,
in turn with the floor (one ``mujoco.mj_step`` + one ``pinocchio.computeAllTerms`` per tick on
the same states) and, where ``tsid`` imports, TSID's tick (:func:`references.multibody_tick`);
the loop is a 2 s two-foot hop run in MuJoCo against MuJoCo + Pinocchio alone on the same
motion (:func:`bid_wbc.bench.bench_multibody_floor`).  ``bid-wbc bench`` reports the same
figures as ``mb_tick_*`` and ``mb_loop_*``.
"""
from __future__ import annotations

import sys
from pathlib import Path

try:
    import bid_wbc  # noqa: F401
except ModuleNotFoundError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bid_wbc.bench import bench_multibody_floor  # noqa: E402
from references import multibody_tick, summary_lines  # noqa: E402

if __name__ == "__main__":
    passes = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    tick = multibody_tick(passes)
    for key, value in tick.items():
        print(f"{key:>28} {value:10.2f}" if isinstance(value, float) else f"{key:>28} {value}")
    print("\n".join(summary_lines(tick)))
    loop = bench_multibody_floor(passes)
    path = "compiled tick" if loop["compiled"] else "Python path"
    print(f"closed loop ({path}) {loop['loop_ticks_per_s']:,.0f} ticks/s, Python path "
          f"{loop['python_loop_ticks_per_s']:,.0f} ticks/s, floor "
          f"{loop['floor_ticks_per_s']:,.0f} ticks/s: {100 * loop['loop_over_floor']:.1f} % / "
          f"{100 * loop['python_loop_over_floor']:.1f} % of the floor")
