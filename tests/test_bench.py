"""``bid-wbc bench --json`` reports every figure of the performance table (docs/performance.md),
with the same-run references of benchmarks/references.py; the reference point-mass loop
(benchmarks/reference_point_mass.py) runs the paper's robot as the package does.  No timing
assertions: what is checked is that the figures exist and the reference's physics."""
from __future__ import annotations

import importlib.util
import json
import math
import sys
import tomllib
from pathlib import Path

import numpy as np

from bid_wbc.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _reference():
    name = "_test_reference_point_mass"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            name, ROOT / "benchmarks" / "reference_point_mass.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def test_bench_json_has_every_figure(capsys):
    assert main(["bench", "--json", "--quick"]) == 0
    results = json.loads(capsys.readouterr().out)
    for key in ("replan_us", "loop_ticks_per_s", "qp_us", "loop_qp_ticks_per_s",
                "mb_wbc_single_us", "mb_wbc_double_us", "mb_wbc_flight_us", "mb_wbc_p99_us",
                "mb_loop_ticks_per_s", "mb_loop_python_ticks_per_s", "mb_floor_ticks_per_s",
                "mb_loop_over_floor", "mb_loop_python_over_floor",
                # the same-run references (benchmarks/references.py)
                "pm_loop_ticks_per_s", "pm_reference_ticks_per_s", "pm_loop_over_reference",
                "mb_tick_single_us", "mb_tick_double_us", "mb_tick_flight_us",
                "mb_tick_floor_single_us", "mb_tick_floor_double_us", "mb_tick_floor_flight_us",
                "mb_tick_single_over_floor", "mb_tick_double_over_floor",
                "mb_tick_flight_over_floor"):
        assert key in results and math.isfinite(results[key]) and results[key] > 0, key
    assert results["mb_tick_fallbacks"] == 0
    if results["mb_tick_tsid"]:   # only where tsid imports (benchmarks/TSID.md)
        for key in ("mb_tick_tsid_single_us", "mb_tick_single_over_tsid",
                    "mb_tick_tsid_double_us", "mb_tick_double_over_tsid"):
            assert math.isfinite(results[key]) and results[key] > 0, key
        assert results["mb_tick_tsid_failures"] == 0


def test_reference_has_the_paper_parameters():
    """The reference's design parameters are the package's paper controller's."""
    template = tomllib.loads((ROOT / "controllers" / "paper.toml").read_text())["template"]
    reference = _reference().PAPER
    for key in ("mass", "gravity", "z_floor", "apex_height", "touchdown_height", "stance_time",
                "sway_offset", "apex_td_min", "swing_height"):
        assert reference[key] == template[key], key


def test_reference_runs_the_point_mass_like_the_package():
    """3 s of the default scenario (from rest to 2 m/s): the reference runs its strides without
    falling, every apex after the first stance within 0.5 mm of the design's 1.1 m, and
    within 0.02 mm of the package's apex of the same flight (both command the tick's mean of
    the planned force; measured: 2 um); every stance foot within 1 mm of the package's (the
    reference's focusing sums over 16 evenly spread times, the package's over 16
    Gauss-Legendre nodes; measured: 0.05 mm)."""
    from bid_wbc.run import RunOptions, simulate
    from bid_wbc.scenario import load_scenario

    reference = _reference()
    duration = 3.0
    ours = simulate("paper", load_scenario("default").with_overrides(duration=duration),
                    RunOptions(tracker="projection"))
    assert ours.summary["status"] == "ok"
    theirs = reference.run(round(duration / 1e-3), reference.load_scenario(), record=True)
    assert min(z for _, _, _, z in theirs["trace"]) > 0.9   # no fall: the CoM stays up

    log, g = ours.log, 9.81
    phase = log["phase"]
    takeoffs = np.flatnonzero((phase[1:] == 0) & (phase[:-1] == 1)) + 1
    apexes = log["com_pos"][takeoffs, 2] + log["com_vel"][takeoffs, 2] ** 2 / (2 * g)
    touchdowns = np.flatnonzero((phase[1:] == 1) & (phase[:-1] == 0)) + 1
    feet = log["foot_pos"][touchdowns, log["stance_leg"][touchdowns]]

    assert theirs["stances"] == len(touchdowns) == ours.summary["steps"] >= 6
    assert len(theirs["apexes"]) == len(apexes) >= 5
    assert np.all(np.abs(np.array(theirs["apexes"]) - 1.1) < 5e-4), theirs["apexes"]
    assert np.all(np.abs(np.array(theirs["apexes"]) - apexes) < 2e-5), \
        np.array(theirs["apexes"]) - apexes
    assert np.all(np.abs(np.array(theirs["touchdowns"]) - feet) < 1e-3), \
        np.array(theirs["touchdowns"]) - feet
    # the reference moves forward with the joystick like the package (2 m/s from 3 s on)
    x_ours = log["com_pos"][-1, 0] + log["com_vel"][-1, 0] * 1e-3
    assert abs(theirs["com_pos"][0] - x_ours) < 0.01


def test_the_multibody_tick_benchmark_replays_the_runs_states():
    """The whole-body tick is timed on the states a run went through: the recorded (q, v) of
    each tick is the simulator's state of that tick in the run's log."""
    from bid_wbc.bench import _hop_scenario, _recorded_wbc_ticks
    from bid_wbc.run import RunOptions, simulate

    ticks: list = []
    with _recorded_wbc_ticks(ticks):
        result = simulate("biped3d_hop", _hop_scenario(0.2),
                          RunOptions(robot="biped3d", gait="two_feet"))
    q_log = result.log["q"]
    assert len(ticks) == len(q_log) == 200
    assert all(np.array_equal(q, q_log[i]) for i, (q, _, _) in enumerate(ticks))
    assert len({q.tobytes() for q, _, _ in ticks}) == len(ticks)
