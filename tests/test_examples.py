"""The example scripts keep working."""
from __future__ import annotations

import runpy
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_planner_only_example_prints_targets_and_a_force_profile(capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["planner_only.py"])
    runpy.run_path(str(EXAMPLES / "planner_only.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "next foot target" in out and "second foot target" in out
    rows = [line.split() for line in out.splitlines() if line.startswith("  0.")]
    assert len(rows) == 7
    assert rows[0][1:] == ["[0.", "0.", "0.]"]  # no leg force at touch-down


def test_run_and_record_example_writes_log_and_html(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["run_and_record.py", str(tmp_path)])
    runpy.run_path(str(EXAMPLES / "run_and_record.py"), run_name="__main__")
    assert (tmp_path / "log.npz").is_file() and (tmp_path / "run.html").stat().st_size > 100_000
    assert capsys.readouterr().out.startswith("ok:")


def run_example(name: str, argv: list[str], monkeypatch) -> int:
    monkeypatch.setattr(sys, "argv", [name, *argv])
    try:
        runpy.run_path(str(EXAMPLES / name), run_name="__main__")
    except SystemExit as exc:  # the multibody examples exit with their status
        return int(exc.code or 0)
    return 0


def test_biped3d_hop_example_prints_apexes_and_tilt_and_records(tmp_path, capsys, monkeypatch):
    html = tmp_path / "hop.html"
    assert run_example("biped3d_hop.py", ["--duration", "1.5", "--html", str(html)], monkeypatch) == 0
    out = capsys.readouterr().out
    assert out.startswith("ok: ") and "two-foot hops" in out and "torso tilt [deg]: max" in out
    apex_line = next(line for line in out.splitlines() if line.startswith("apex heights"))
    heights = [float(h) for h in apex_line.split(":")[-1].split()]
    assert len(heights) >= 2 and all(1.0 < h < 1.2 for h in heights)
    assert html.stat().st_size > 100_000


def test_biped3d_alternate_example_alternates_legs(capsys, monkeypatch):
    assert run_example("biped3d_hop_alternate.py", ["--duration", "1.5"], monkeypatch) == 0
    out = capsys.readouterr().out
    assert out.startswith("ok: ") and "single-leg stances" in out
    legs = next(line for line in out.splitlines() if line.startswith("stance legs:")).split()[-1]
    assert len(legs) >= 3 and legs.startswith("LRL")


def test_biped3d_run_example_reports_the_run(capsys, monkeypatch):
    assert run_example("biped3d_run.py", ["--duration", "2.0"], monkeypatch) == 0
    out = capsys.readouterr().out
    assert out.startswith("ok") and "stances; touch-down error" in out
