"""Blind floor changes on biped3d in MuJoCo (issue 21): ``bid-wbc run --robot biped3d --speed
1,0 --floor-height +-0.1 --floor-step 6 --duration 10``.  From the 6th touch-down on the floor
is 10 cm higher or lower; the template is not told (it plans on the ground its feet sense,
bid_wbc/sensed_ground.py).  Every number comes from the log's raw fields (tests/mb_measure.py):
the sole heights from ``foot_pos`` at each touch-down, the CoM from ``com_pos``."""
from __future__ import annotations

import json

import numpy as np
import pytest

from bid_wbc.cli import main
from bid_wbc.errors import ConfigError
from bid_wbc.run import RunOptions
from bid_wbc.scenario import load_scenario
from bid_wbc.sim.faults import Faults
from bid_wbc.validation import check_faults

import mb_measure as mb

STEP = 6
_RUNS: dict = {}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """The command line's log and summary for a floor change of ``dz`` [m] (each run once)."""
    def get(dz: float):
        if dz not in _RUNS:
            out = tmp_path_factory.mktemp(f"floor_{dz:+.2f}")
            argv = ["run", "--robot", "biped3d", "--speed", "1,0", "--floor-height", str(dz),
                    "--floor-step", str(STEP), "--duration", "10", "--out", str(out), "--quiet"]
            code = main(argv)
            log = dict(np.load(out / "log.npz", allow_pickle=True))
            summary = json.loads((out / "summary.json").read_text())
            _RUNS[dz] = (code, log, summary)
        return _RUNS[dz]
    return get


def soles_at_touchdowns(log) -> np.ndarray:
    """The stance foot's sole height at each touch-down [m] (the log's ``foot_pos``)."""
    return np.array([log["foot_pos"][a, int(log["stance_leg"][a]), 2] for a, _ in mb.stances(log)])


@pytest.mark.parametrize("dz", [0.1, -0.1])
def test_blind_floor_change_at_1_m_s(run, dz):
    code, log, summary = run(dz)
    assert code == 0 and summary["status"] == "ok", summary["reason"]
    assert summary["qp_fallbacks"] == 0
    mb.assert_no_fallback_and_torques_within_limits(log, "biped3d")
    soles = soles_at_touchdowns(log)
    assert len(soles) >= 24
    # the floor really moved in MuJoCo: the feet stand on it from the 6th touch-down on
    assert np.all(np.abs(soles[:STEP - 1]) < 0.01), soles[:STEP]
    assert np.all(np.abs(soles[STEP - 1:] - dz) < 0.01), soles[STEP - 1:]
    # the template was not told: its foot targets stay on the old floor until a foot touches
    # the new one, and are on the new one from the touch-down after the change on
    starts = [a for a, _ in mb.stances(log)]
    on_new = log["foot_contact"].astype(bool) & (np.abs(log["foot_pos"][:, :, 2] - dz) < 0.01)
    sensed = np.flatnonzero(on_new.any(axis=1))[0]
    assert np.all(log["foot_targets"][:sensed, :, 2] == 0.0)
    assert sensed > starts[STEP - 2]
    assert np.all(np.abs(log["foot_targets"][starts[STEP - 1]:, :, 2] - dz) < 0.01)
    # running on: the design touch-down height above the new floor, the speed, upright
    t_change = log["t"][starts[STEP - 1]]
    times, com_error, foot_error = mb.touchdown_errors(log)
    late = times >= t_change + 2.0
    td_height = np.array([log["com_pos"][a, 2] for a in starts]) - soles
    assert np.all(np.abs(td_height[STEP + 3:] - td_height[STEP - 2]) < 0.02)
    assert com_error[late].max() < 0.05 and foot_error[late].max() < 0.02
    assert abs(mb.mean_speed_last(log, 4.0) - 1.0) < 0.1
    assert mb.tilt_deg(log)[log["t"] >= 3.0].max() < 12.0


def test_the_floor_change_is_refused_in_drake():
    """Drake has no moving floor: one ConfigError naming the field, before anything runs."""
    options = RunOptions(robot="biped3d", engine="drake",
                         faults=Faults(floor_height=0.1, floor_step=STEP))
    with pytest.raises(ConfigError) as info:
        check_faults(load_scenario("default"), options)
    assert info.value.field == "faults.floor_height" and "Drake" in str(info.value)
    assert len(str(info.value).splitlines()) == 1
