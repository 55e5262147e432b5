"""``bid_wbc.reproduce``: a quick run (short durations, few speeds, coarse bisections) writes the
figures and the table, and its numbers pass physics sanity checks that could fail."""
from __future__ import annotations

import io
import json
import math

import pytest

from bid_wbc.reproduce import REQUIRED_KEYS, reproduce
from bid_wbc.reproduce.common import Progress
from bid_wbc.reproduce.limits import bisect
from bid_wbc.reproduce.table import fmt

FIGURES = ("fig7_force_profiles.png", "fig8_joystick_tracking.png", "fig9_phase_plots.png",
           "fig10_force_compression.png", "fig11_force_profiles.png", "fig12_cmp_deviation.png")


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    docs = tmp_path_factory.mktemp("docs")
    results = reproduce(out, quick=True, progress=False, docs_dir=docs)
    return out, docs, results


def _values(value):
    if isinstance(value, dict):
        for v in value.values():
            yield from _values(v)
    else:
        yield value


def test_files_exist(quick):
    out, docs, _ = quick
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000, name
        assert (docs / "img" / "repro" / name).is_file(), name
        assert f"]({name})" in (out / "reproduction.md").read_text()
        assert f"](img/repro/{name})" in (docs / "reproduction.md").read_text()
    assert (out / "reproduction.json").is_file()


def test_json_has_every_key_with_finite_values(quick):
    out, _, _ = quick
    data = json.loads((out / "reproduction.json").read_text())
    for key in REQUIRED_KEYS:
        assert key in data, key
        record = data[key]
        assert {"ours", "paper", "unit", "definition", "note"} <= set(record), key
        values = list(_values(record["ours"]))
        assert values and all(isinstance(v, (int, float)) and math.isfinite(v) for v in values), \
            (key, record["ours"])
    assert set(data["limit_cycle_distance_mm"]["ours"]) == {"x", "y", "z"}
    for key, paper in (("downward_force_limit_N", 750.0), ("lateral_force_survived_N", 10_000.0),
                       ("cmp_first_stance_mm", 22.0), ("cmp_steady_mm", 6.0),
                       ("speed_force_unchanged_up_to_mps", 10.0), ("loop_ticks_per_s", 1000.0)):
        assert data[key]["paper"] == paper, key
    assert data["meta"]["quick"] is True


def test_downward_limit_inside_the_quick_bracket(quick):
    _, _, results = quick
    search = results["details"]["limits"]["downward"]
    assert not search["survived_bound"] and not search["below_bracket"]
    assert 500.0 < results["downward_force_limit_N"]["ours"] < 1100.0
    # at the limit the CoM sinks far below the touch-down height before it recovers
    assert search["limit_run"]["min_com_height_m"] < 0.8


def test_downward_limit_higher_with_stance_replanning(quick):
    _, docs, results = quick
    search = results["details"]["limits"]["downward_replan"]
    assert not search["survived_bound"] and not search["below_bracket"]
    assert results["downward_force_limit_replan_N"]["ours"] > 1100.0
    assert results["downward_force_limit_replan_N"]["ours"] > results["downward_force_limit_N"]["ours"]
    assert results["downward_force_limit_replan_N"]["paper"] is None
    assert "| downward force, stance replanning |" in (docs / "reproduction.md").read_text()


def test_lateral_force_unbounded_without_a_leg_limit(quick):
    _, _, results = quick
    assert results["details"]["limits"]["lateral"]["survived_bound"]
    assert results["lateral_force_survived_N"]["ours"] >= 100_000.0
    # legs of tens of metres at the paper's 10 kN, and a finite limit with a 1.5 m leg
    assert 10.0 < results["lateral_leg_length_max_m"]["ours"] < 200.0
    assert results["lateral_force_leg_limited_N"]["ours"] < 2000.0


def test_cmp_first_stance_wider_than_steady(quick):
    _, _, results = quick
    first, steady = results["cmp_first_stance_mm"]["ours"], results["cmp_steady_mm"]["ours"]
    assert first > 2.0 * steady
    assert 10.0 < first < 40.0 and 1.0 < steady < 15.0
    # the logged CMP and the exact CMP of the stance polynomials agree to 1 mm
    detail = results["details"]["fig12"]
    assert abs(detail["first_from_plan_mm"] - first) < 1.0


def test_fz_identical_across_speeds(quick):
    _, _, results = quick
    # the template's F_z does not depend on the horizontal speed; the projection changes it a little
    assert results["fig11_fz_spread_percent"]["ours"] < 1.5
    assert results["details"]["speeds"]["fz_spread_direct_percent"] < 1e-6
    assert results["speed_force_unchanged_up_to_mps"]["ours"] >= 10.0
    stiffness = results["details"]["speeds"]["stiffness"]
    assert stiffness["15"]["ratio"] < stiffness["0"]["ratio"]  # more degressive when faster


def test_fig9_returns_to_the_unperturbed_cycle(quick):
    _, _, results = quick
    for axis, detail in results["details"]["fig9"]["per_axis"].items():
        assert detail["status"] == "ok", axis
        assert detail["final_to_unperturbed_mm"] < 5.0, axis
        assert detail["pushed_cycle_offset_mm"] > 10.0, axis  # the push moves the cycle


def test_loop_speeds_positive(quick):
    _, _, results = quick
    assert results["loop_ticks_per_s"]["ours"] > 0
    assert results["loop_qp_ticks_per_s"]["ours"] > 0


def test_bisect_finds_the_boundary():
    calls = []

    def survive(force):
        calls.append(force)
        return {"force_N": force, "survived": force < 123.4}

    res = bisect(survive, 0.0, 1000.0, 1.0)
    assert res["limit_N"] < 123.4 <= res["first_fall"]["force_N"]
    assert res["first_fall"]["force_N"] - res["limit_N"] <= 1.0
    assert bisect(survive, 0.0, 100.0, 1.0)["survived_bound"]
    assert bisect(survive, 200.0, 300.0, 1.0)["below_bracket"]


def test_progress_and_format():
    stream = io.StringIO()
    bar = Progress(2, stream=stream)
    with bar.task("fig9 force y"):
        pass
    assert stream.getvalue().startswith("[1/2] fig9 force y ... ")
    assert stream.getvalue().endswith(" s\n")
    assert fmt(None) == "-" and fmt(12345.6) == "12,346" and fmt({"x": 0.5}) == "x: 0.50"


def test_example_script_passes_its_options(quick, tmp_path, capsys, monkeypatch):
    import runpy
    import sys
    from pathlib import Path

    import bid_wbc.reproduce as repro

    calls = []

    def fake_reproduce(out, quick=False, docs_dir=None, **kwargs):
        calls.append((out, quick, docs_dir))
        return quick_results

    quick_results = quick[2]
    monkeypatch.setattr(repro, "reproduce", fake_reproduce)
    monkeypatch.setattr(sys, "argv", ["reproduce_paper.py", "--out", str(tmp_path), "--quick",
                                      "--docs", str(tmp_path / "docs")])
    script = Path(__file__).resolve().parents[1] / "examples" / "reproduce_paper.py"
    runpy.run_path(str(script), run_name="__main__")
    assert calls == [(str(tmp_path), True, str(tmp_path / "docs"))]
    out = capsys.readouterr().out
    assert "downward_force_limit_N" in out and "paper" in out
