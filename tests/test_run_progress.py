"""`bid-wbc run` shows a progress line on a terminal (simulated time, ticks/s, ETA; rewritten
with '\\r', erased at the end), nothing when stderr is not a terminal or with --quiet, and says
before the run when an --html page will exceed 50 MB.  The progress reads the wall clock only
for the display: the log is bit-identical with or without it."""
from __future__ import annotations

import io
import re
import sys

import numpy as np
import pytest

import bid_wbc.progress
import bid_wbc.run
from bid_wbc.cli import HTML_NOTE_BYTES, main
from bid_wbc.progress import RunProgress, clock_text
from bid_wbc.viz.recording import estimate_html_bytes


class FakeTTY(io.StringIO):
    """A terminal as far as anyone asks."""

    def isatty(self) -> bool:
        return True


class FakeClock:
    """Advances ``step`` seconds at every call."""

    def __init__(self, step: float, now: float = 1000.0):
        self.step, self.now, self.calls = step, now, 0

    def __call__(self) -> float:
        self.calls += 1
        value = self.now
        self.now += self.step
        return value


LINE = re.compile(r"run: \d+\.\d\d / \d+\.\d\d s simulated +\d+%  [\d,]+ ticks/s  "
                  r"ETA (\d+:)?\d+:\d\d")


def test_clock_text():
    assert clock_text(0) == "0:00" and clock_text(62.4) == "1:02" and clock_text(3723) == "1:02:03"


def test_line_after_two_seconds_then_every_fifth_of_a_second_then_erased():
    stream = FakeTTY()
    progress = RunProgress(100, 0.01, stream, clock=FakeClock(0.25))
    for _ in range(8):               # ticks 1-8: 0 to 1.75 s after the first tick
        progress.on_tick({})
    assert stream.getvalue() == ""
    progress.on_tick({})             # tick 9: 2.0 s, 8 ticks since the first: 4 ticks/s
    first = "run: 0.09 / 1.00 s simulated    9%  4 ticks/s  ETA 0:23"
    assert stream.getvalue() == "\r" + first
    progress.on_tick({})             # 2.25 s: redrawn (more than 0.2 s later)
    second = "run: 0.10 / 1.00 s simulated   10%  4 ticks/s  ETA 0:22"
    assert stream.getvalue() == "\r" + first + "\r" + second
    for _ in range(90):
        progress.on_tick({})
    parts = stream.getvalue().split("\r")[1:]
    assert len(parts) == 92 and all(LINE.fullmatch(p.rstrip()) for p in parts)
    assert parts[-1] == "run: 1.00 / 1.00 s simulated  100%  4 ticks/s  ETA 0:00"
    progress.close()
    assert stream.getvalue().endswith("\r" + " " * len(parts[-1]) + "\r")
    progress.close()                 # once
    assert stream.getvalue().count("\r" + " " * len(parts[-1]) + "\r") == 1


def test_redraws_are_throttled_and_a_short_run_prints_nothing():
    stream = FakeTTY()
    progress = RunProgress(10_000, 0.001, stream, clock=FakeClock(0.001))  # 1000 ticks/s
    for _ in range(10_000):
        progress.on_tick()
    # drawn from 2 s on, at most every 0.2 s: (10 - 2) / 0.2 = 40 intervals
    parts = stream.getvalue().split("\r")[1:]
    assert len(parts) in (40, 41) and parts[0].startswith("run: 2.00 / 10.00 s simulated")
    shown = [float(p.split()[1]) for p in parts]
    assert all(b - a >= 0.2 - 1e-9 for a, b in zip(shown, shown[1:]))
    progress.close()
    quick = FakeTTY()
    progress = RunProgress(1000, 0.001, quick, clock=FakeClock(0.001))
    for _ in range(1000):
        progress.on_tick()
    progress.close()
    assert quick.getvalue() == ""


def test_only_on_a_terminal():
    assert RunProgress.for_stream(10, 0.001, io.StringIO()) is None
    assert RunProgress.for_stream(10, 0.001, FakeTTY()) is not None

    class Closed(io.StringIO):
        def isatty(self):
            raise ValueError("I/O operation on closed file")
    assert RunProgress.for_stream(10, 0.001, Closed()) is None


def _run(tmp_path, monkeypatch, stderr, *extra) -> tuple[int, str, dict]:
    """``bid-wbc run`` of 1 s with ``stderr`` as sys.stderr and a clock of 1/256 s a call."""
    monkeypatch.setattr(sys, "stderr", stderr)
    monkeypatch.setattr(bid_wbc.progress, "wall_clock", FakeClock(1 / 256))
    out = tmp_path / f"out{len(list(tmp_path.iterdir()))}"
    code = main(["run", "--duration", "1", "--out", str(out), *extra])
    monkeypatch.undo()
    with np.load(out / "log.npz") as data:
        log = {key: data[key] for key in data.files}
    return code, stderr.getvalue(), log


def assert_same_log(a: dict, b: dict) -> None:
    assert set(a) == set(b)
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].tobytes() == b[key].tobytes(), key


@pytest.mark.parametrize("robot", [[], ["--robot", "biped3d", "--controller", "biped3d_hop",
                                        "--speed", "0,0"]], ids=["point_mass", "biped3d"])
def test_cli_progress_on_a_terminal_and_the_same_log_without_it(tmp_path, monkeypatch, capsys,
                                                                robot):
    code, text, shown = _run(tmp_path, monkeypatch, FakeTTY(), *robot)
    assert code == 0
    parts = text.split("\r")
    assert parts[0] == "" and parts[-1] == ""
    lines, erase = parts[1:-2], parts[-2]
    # first drawn at tick 513: 512 ticks in 2 s after the first -> 256 ticks/s
    assert lines[0] == "run: 0.51 / 1.00 s simulated   51%  256 ticks/s  ETA 0:02"
    assert len(lines) > 5 and all(LINE.fullmatch(line.rstrip()) for line in lines), lines
    assert erase == " " * max(len(line) for line in lines[-1:])
    assert capsys.readouterr().out.startswith("ok: ")   # the summary stays on stdout
    for stderr, flags in ((io.StringIO(), ()), (FakeTTY(), ("--quiet",))):
        code, text, log = _run(tmp_path, monkeypatch, stderr, *robot, *flags)
        assert code == 0 and text == ""                 # not a terminal, or --quiet: nothing
        assert_same_log(shown, log)


def test_html_size_estimate_follows_the_measured_pages(tmp_path):
    sizes = {}
    for seconds in (1, 4):
        page = tmp_path / f"{seconds}.html"
        assert main(["run", "--no-qp", "--duration", str(seconds), "--html", str(page)]) == 0
        sizes[seconds] = page.stat().st_size
    for seconds, size in sizes.items():
        assert estimate_html_bytes(seconds * 1000, 0.001) == pytest.approx(size, rel=0.05)
    growth = estimate_html_bytes(4000, 0.001) - estimate_html_bytes(1000, 0.001)
    assert growth == pytest.approx(sizes[4] - sizes[1], rel=0.25)
    # the frames follow simulated time: dt does not change the size of a run of that length
    assert estimate_html_bytes(2000, 0.002) == estimate_html_bytes(4000, 0.001)
    # a multibody robot: its visual geometry and meshes (the G1's 14.5 MB of STL, base64)
    assert estimate_html_bytes(1000, 0.001, "biped3d") > estimate_html_bytes(1000, 0.001)
    assert estimate_html_bytes(1000, 0.001, "g1") > 19e6


@pytest.mark.parametrize("argv, note", [
    (["--duration", "600"], "about 66 MB (600 s simulated"),            # point mass
    (["--robot", "g1", "--speed", "0,0", "--duration", "200"], "about 53 MB (200 s simulated"),
    (["--robot", "biped3d", "--duration", "300"], None),                # 43 MB: no note
    (["--duration", "600", "--quiet"], None),
])
def test_html_size_note_before_the_run(tmp_path, monkeypatch, capsys, argv, note):
    started = []

    def interrupted(*args, **kwargs):   # the run itself is not needed: Ctrl-C at its start
        started.append(capsys.readouterr().err)
        raise KeyboardInterrupt
    monkeypatch.setattr(bid_wbc.run, "simulate", interrupted)
    page = tmp_path / "run.html"
    assert main(["run", *argv, "--html", str(page)]) == 130
    assert not page.exists()
    if note is None:
        assert started == [""]
    else:
        assert len(started) == 1 and started[0].count("\n") == 1
        assert started[0].startswith(f"bid-wbc: --html {page} will be {note}"), started[0]
        assert estimate_html_bytes(1_000_000, 0.001) > HTML_NOTE_BYTES
