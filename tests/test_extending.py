"""docs/extending.md: its first Python block runs as it stands, and the plant and template it
writes do what they say (checked from the logs, not from their own bookkeeping)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"
G = 9.81


@pytest.fixture(scope="module")
def example():
    code = re.search(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S).group(1)
    namespace: dict = {"__name__": "extending_example"}
    exec(compile(code, str(DOC), "exec"), namespace)
    return namespace


def test_each_part_is_under_40_lines(example):
    code = re.search(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S).group(1)
    for name in ("class DraggedPointMass", "class SpringHopper"):
        body = code.split(name, 1)[1].split("\n\n\n", 1)[0]
        assert len(body.splitlines()) < 40, name


def test_the_dragged_plant_integrates_its_drag(example):
    """m dv/dt = F_leg + F_ext + m g - c |v| v, held over each tick (exact integration)."""
    result = example["windy"]
    assert result.summary["status"] == "ok"
    log, dt, mass = result.log, result.summary["dt"], 50.0
    v = log["com_vel"]
    drag = -0.5 * np.linalg.norm(v[:-1], axis=1)[:, None] * v[:-1]
    force = log["f_leg"][:-1] + log["f_ext"][:-1] + drag + [0.0, 0.0, -mass * G]
    np.testing.assert_allclose(mass * np.diff(v, axis=0) / dt, force, rtol=0, atol=1e-6)
    assert np.abs(drag).max() > 1.0  # the drag acted


def test_the_spring_hopper_hops_on_alternating_legs(example):
    result = example["hopping"]
    assert result.summary["status"] == "ok" and result.summary["steps"] >= 10
    log = result.log
    starts = np.flatnonzero(np.diff(log["phase"].astype(int)) == 1) + 1
    legs = log["stance_leg"][starts]
    assert np.all(legs[1:] != legs[:-1])
    # apexes of the flights from their ballistic state: held near the 1.1 m it aims for
    lift = np.flatnonzero(np.diff(log["phase"].astype(int)) == -1) + 1
    z, zdot = log["com_pos"][lift, 2], log["com_vel"][lift, 2]
    apex = z + zdot ** 2 / (2 * G)
    assert np.all((apex > 1.0) & (apex < 1.25))
    # in stance the leg force is the spring's, along the leg to the foot under the CoM
    stance = log["phase"] == 1
    assert np.abs(log["f_leg"][stance, :2]).max() < 1e-9 + 0.05 * log["f_leg"][stance, 2].max()
