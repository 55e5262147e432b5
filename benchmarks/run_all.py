"""All benchmarks of the performance table (docs/performance.md) (the same as ``bid-wbc bench``), repeated to show spread.

    python benchmarks/run_all.py [REPEATS]

Prints each figure's median over REPEATS (default 3) runs of ``bid_wbc.bench.run_benchmarks``
and the range; docs/performance.md is filled from this output.
"""
from __future__ import annotations

import statistics
import sys

from bid_wbc.bench import run_benchmarks


def main(repeats: int = 3) -> None:
    runs = [run_benchmarks() for _ in range(repeats)]
    for key in runs[0]:
        values = [run[key] for run in runs if isinstance(run.get(key), float)]
        if values:
            print(f"{key:>24}: median {statistics.median(values):10,.1f}"
                  f"   range {min(values):,.1f} - {max(values):,.1f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
