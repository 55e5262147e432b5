"""Shared fixtures: the paper's parameters and cached closed-loop runs (each run once per session)."""
from __future__ import annotations

import functools

import numpy as np
import pytest

from bid_wbc.config import load_controller
from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario
from bid_wbc.sim import ForceWindow

G = 9.81


@pytest.fixture(scope="session")
def paper():
    return load_controller("paper")


@functools.lru_cache(maxsize=None)
def cached_run(tracker: str, duration: float, vx: float = 2.0, vy: float = 0.0, yaw_rate: float = 0.0,
               push: tuple | None = None, record_plan: bool = False):
    """A closed-loop run with a constant joystick, cached across tests."""
    pushes = (ForceWindow(*push),) if push else ()
    scenario = Scenario(duration=duration, joystick=JoystickSchedule.constant(vx, vy, yaw_rate),
                        pushes=pushes, name="test")
    return simulate("paper", scenario, RunOptions(tracker=tracker, record_plan=record_plan))


def assert_finite_log(log: dict) -> None:
    for name, values in log.items():
        assert np.all(np.isfinite(values)), f"non-finite values in log[{name!r}]"
