"""Timing of the whole-body control tick and the closed loop of the multibody biped biped3d.

    python benchmarks/bench_multibody.py [SAMPLES]     # medians [us], p99 [us], loop [ticks/s]

The tick (Pinocchio update ``MultibodyController.observe(q, v)`` + ``solve(FootCommand)``) is
timed on the states and commands of a 2 s two-foot and a 2 s alternating hop-in-place run,
replayed in order (see :func:`bid_wbc.bench.bench_multibody_tick`); the loop is a 2 s two-foot
hop run in MuJoCo.  ``bid-wbc bench`` reports the same figures as ``mb_*``.
"""
from __future__ import annotations

import sys
from pathlib import Path

try:
    import bid_wbc  # noqa: F401
except ModuleNotFoundError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bid_wbc.bench import bench_multibody_loop, bench_multibody_tick  # noqa: E402

if __name__ == "__main__":
    samples = int(sys.argv[1]) if len(sys.argv) > 1 else 300
    for key, value in bench_multibody_tick(samples).items():
        print(f"{key:>16} {value:10.1f}")
    print(f"{'loop_ticks_per_s':>16} {bench_multibody_loop():10.1f}")
