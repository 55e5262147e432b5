"""Run the template + whole-body QP on the paper's point mass and write an HTML recording.

    python examples/run_and_record.py [OUT_DIR]

Writes OUT_DIR/log.npz, OUT_DIR/summary.json and OUT_DIR/run.html (open it in a browser).
"""
from __future__ import annotations

import sys
from pathlib import Path

from bid_wbc.run import RunOptions, simulate
from bid_wbc.viz import write_html


def main(out_dir: str = "out") -> None:
    result = simulate("paper", "default", RunOptions(tracker="qp", record_plan=True))
    out = result.save(out_dir)
    html = write_html(result.log, Path(out) / "run.html", mass=50.0)
    summary = result.summary
    print(f"{summary['status']}: {summary['steps']} steps, mean speed {summary['mean_speed']:.2f} m/s,"
          f" {summary['qp_fallbacks']} QP fallbacks; wrote {out}/log.npz and {html}")


if __name__ == "__main__":
    main(*sys.argv[1:2])
