"""All benchmarks of the performance table (docs/performance.md), the same as ``bid-wbc bench``,
repeated over passes, each with its same-run reference.

    python benchmarks/run_all.py [PASSES]          # default 3

Prints, for each figure of ``bid_wbc.bench.run_benchmarks``, the median over PASSES runs and the
range; then the figures of ``benchmarks/references.py`` with PASSES passes (the package's
point-mass loop against the reference loop, the biped3d whole-body tick against MuJoCo +
Pinocchio's floor and, where ``tsid`` imports, TSID's tick: each pass times a figure and its
reference in turn), each a median over the passes, and the ratios with the absolute figures
beside them.  docs/performance.md is filled from this output; the machine's speed changes
between sessions, so the ratios are the figures to compare.
"""
from __future__ import annotations

import statistics
import sys
from pathlib import Path

try:
    import bid_wbc  # noqa: F401
except ModuleNotFoundError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bid_wbc.bench import run_benchmarks  # noqa: E402
from references import run_references, summary_lines  # noqa: E402


def main(passes: int = 3) -> None:
    runs = [run_benchmarks() for _ in range(passes)]
    for key in runs[0]:
        values = [run[key] for run in runs if isinstance(run.get(key), float)]
        if values:
            print(f"{key:>32}: median {statistics.median(values):10,.2f}"
                  f"   range {min(values):,.2f} - {max(values):,.2f}")
    references = run_references(passes)
    print()
    for key, value in references.items():
        print(f"{key:>32}: {value:10,.2f}" if isinstance(value, float) else f"{key:>32}: {value}")
    print()
    print("\n".join(summary_lines(references)))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
