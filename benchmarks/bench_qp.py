"""Timing of the whole-body QP on the point mass (see :mod:`bid_wbc.wbc.benchmark`).

    python benchmarks/bench_qp.py            # prints the medians [us]
"""
from __future__ import annotations

import sys
from pathlib import Path

try:
    import bid_wbc  # noqa: F401
except ModuleNotFoundError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bid_wbc.wbc.benchmark import bench_qp, qp_solve_times, stance_sequence  # noqa: E402

__all__ = ["bench_qp", "qp_solve_times", "stance_sequence"]

if __name__ == "__main__":
    bench_qp(300)  # warm up
    for key, value in bench_qp().items():
        print(f"{key:16s} {value:10.3f}")
