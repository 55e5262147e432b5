"""``bid-wbc bench --json`` reports every figure of the performance table (docs/performance.md) (no timing assertions)."""
from __future__ import annotations

import json
import math

from bid_wbc.cli import main


def test_bench_json_has_every_figure(capsys):
    assert main(["bench", "--json", "--quick"]) == 0
    results = json.loads(capsys.readouterr().out)
    for key in ("replan_us", "loop_ticks_per_s", "qp_us", "loop_qp_ticks_per_s",
                "mb_wbc_single_us", "mb_wbc_double_us", "mb_wbc_flight_us", "mb_wbc_p99_us",
                "mb_loop_ticks_per_s"):
        assert key in results and math.isfinite(results[key]) and results[key] > 0
