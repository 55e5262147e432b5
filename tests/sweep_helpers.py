"""TEST-ONLY run functions for tests/test_sweep.py (not part of bid_wbc).

They wrap the real run, :func:`bid_wbc.sweep.runner.execute`, and misbehave on purpose for
marked push magnitudes, so that the tests can check that a sweep survives a worker that dies
and a worker that hangs:

* ``push_force == CRASH_FORCE``: the worker process exits at once (``os._exit(3)``, as a
  segfault or the OOM killer would end it, with no Python cleanup);
* ``push_force == HANG_FORCE``: the worker sleeps, silent, far beyond any time budget.
"""
from __future__ import annotations

import os
import time

from bid_wbc.sweep.runner import execute

CRASH_FORCE = 666.0
HANG_FORCE = 777.0


def crash_or_run(task):
    """Kill the worker (CRASH_FORCE), hang it (HANG_FORCE), else run the task."""
    force = task.params["push_force"]
    if force == CRASH_FORCE:
        os._exit(3)
    if force == HANG_FORCE:
        time.sleep(3600)
    return execute(task)
