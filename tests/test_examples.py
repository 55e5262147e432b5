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
